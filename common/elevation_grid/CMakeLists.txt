# terrain_elevation_grid: the fine elevation grid with labels, the coarse virtual grid (eq. 4),
# spherical variance and footprint queries. No DDS, no PCL: the planner links it.
terrain_add_proto_library(terrain_elevation_grid_proto
  PROTOS elevation_grid_options.proto
  DEPS terrain_config_proto)

add_library(terrain_elevation_grid src/elevation_grid.cpp)
target_include_directories(terrain_elevation_grid PUBLIC include)
target_link_libraries(terrain_elevation_grid
  PUBLIC terrain_elevation_grid_proto terrain_classes terrain_map_types Eigen3::Eigen Threads::Threads
  PRIVATE terrain_core)
terrain_set_warnings(terrain_elevation_grid)

# terrain_elevation_grid_io: raster exchange folder, PCD and float TIFF + world file export.
find_package(PCL 1.13 REQUIRED COMPONENTS common io)
add_library(terrain_elevation_grid_io src/export.cpp)
target_include_directories(terrain_elevation_grid_io PUBLIC include)
target_include_directories(terrain_elevation_grid_io SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(terrain_elevation_grid_io PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(terrain_elevation_grid_io
  PUBLIC terrain_elevation_grid terrain_raster
  PRIVATE ${PCL_COMMON_LIBRARIES} ${PCL_IO_LIBRARIES} opencv_core opencv_imgcodecs)
terrain_set_warnings(terrain_elevation_grid_io)

if(TERRAIN_BUILD_TESTS)
  terrain_add_gtest(elevation_grid_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/elevation_grid_test.cpp
    DEPS terrain_elevation_grid terrain_elevation_grid_io terrain_raster
         ${PCL_COMMON_LIBRARIES} ${PCL_IO_LIBRARIES}
    TIMEOUT 120 LABELS asan)
  target_include_directories(elevation_grid_test SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
endif()

if(TERRAIN_BUILD_BENCHMARKS)
  add_executable(bench_grid ${CMAKE_SOURCE_DIR}/tests/bench/bench_grid.cpp)
  target_link_libraries(bench_grid PRIVATE terrain_elevation_grid benchmark::benchmark)
  set_target_properties(bench_grid PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  terrain_set_warnings(bench_grid)
endif()
