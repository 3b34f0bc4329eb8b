# terrain_sim: seeded procedural world, RGB-D camera model, CPU ray-casting renderer, and the
# writer of simulated datasets (TUM layout + ground-truth rasters). No DDS.
terrain_add_proto_library(terrain_sim_proto
  PROTOS sim_options.proto
  DEPS terrain_config_proto)

add_library(terrain_sim
  src/noise.cpp
  src/moving_objects.cpp
  src/world.cpp
  src/scenes.cpp
  src/trajectory.cpp
  src/renderer.cpp
  src/simulator.cpp)
target_include_directories(terrain_sim PUBLIC include)
target_link_libraries(terrain_sim
  PUBLIC terrain_sim_proto terrain_dataset terrain_raster terrain_classes Eigen3::Eigen
  PRIVATE terrain_core terrain_config opencv_core opencv_imgproc opencv_imgcodecs Threads::Threads)
terrain_set_warnings(terrain_sim)

if(TERRAIN_BUILD_TESTS)
  terrain_add_gtest(sim_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/sim_test.cpp
    DEPS terrain_sim terrain_dataset terrain_raster terrain_classes terrain_test_files
    TIMEOUT 120)
endif()

if(TERRAIN_BUILD_BENCHMARKS)
  add_executable(bench_sim ${CMAKE_SOURCE_DIR}/tests/bench/bench_sim.cpp)
  target_link_libraries(bench_sim PRIVATE terrain_sim terrain_core)
  set_target_properties(bench_sim PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  terrain_set_warnings(bench_sim)
endif()
