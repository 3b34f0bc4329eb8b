# terrain_raster: the raster exchange format (height.tiff, classes.png, grid.json) of DESIGN.md.
find_package(nlohmann_json 3 REQUIRED)

add_library(terrain_raster src/raster.cpp)
target_include_directories(terrain_raster PUBLIC include)
target_link_libraries(terrain_raster
  PRIVATE opencv_core opencv_imgcodecs nlohmann_json::nlohmann_json)
terrain_set_warnings(terrain_raster)

if(TERRAIN_BUILD_TESTS)
  terrain_add_gtest(raster_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/raster_test.cpp
    DEPS terrain_raster terrain_test_files
    TIMEOUT 60 LABELS asan)
endif()
