# terrain_map_types: the domain types every stage shares -- block and region keys, the spatial
# shard of a region, the ground plane, a region's voxel columns, the camera model and the
# registered RGB-D frame. Plain data plus the arithmetic that defines them; no DDS, no OctoMap.
# The wire forms are in idl/, their converters in common/msg_conversions.
add_library(terrain_map_types
  src/keys.cpp
  src/shard.cpp
  src/camera_model.cpp)
target_include_directories(terrain_map_types PUBLIC include)
target_link_libraries(terrain_map_types PUBLIC Eigen3::Eigen opencv_core)
terrain_set_warnings(terrain_map_types)

if(TERRAIN_BUILD_TESTS)
  terrain_add_gtest(map_types_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/map_types_test.cpp
    DEPS terrain_map_types
    TIMEOUT 60 LABELS asan)
endif()
