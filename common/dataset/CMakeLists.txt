# terrain_dataset: RGB-D frames in the TUM RGB-D layout (and NYU-style PGM), read and write.
find_package(nlohmann_json 3 REQUIRED)

terrain_add_proto_library(terrain_dataset_proto
  PROTOS dataset_options.proto
  DEPS terrain_config_proto)

add_library(terrain_dataset
  src/frame.cpp
  src/depth_io.cpp
  src/reader.cpp
  src/writer.cpp)
target_include_directories(terrain_dataset PUBLIC include)
target_link_libraries(terrain_dataset
  PUBLIC terrain_dataset_proto terrain_map_types Eigen3::Eigen
  PRIVATE terrain_core opencv_core opencv_imgcodecs nlohmann_json::nlohmann_json)
terrain_set_warnings(terrain_dataset)

if(TERRAIN_BUILD_TESTS)
  terrain_add_gtest(dataset_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/dataset_test.cpp
    DEPS terrain_dataset opencv_core opencv_imgcodecs
    TIMEOUT 60 LABELS asan)
endif()
