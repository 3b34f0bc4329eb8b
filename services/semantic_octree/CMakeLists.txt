# semantic_octree: OctoMap voxels with colour / elevation statistics, ground plane,
# classification blocks (issue 5). lib/ is the pure library (no DDS).
add_subdirectory(lib)

if(TERRAIN_BUILD_TESTS)
  terrain_add_gtest(semantic_octree_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/semantic_octree_test.cpp
    DEPS terrain_semantic_octree terrain_core ${OpenCV_LIBS}
    TIMEOUT 120)
  target_compile_definitions(semantic_octree_test PRIVATE
    TERRAIN_SOURCE_DIR_DEFAULT="${CMAKE_SOURCE_DIR}")
endif()

if(TERRAIN_BUILD_BENCHMARKS)
  add_executable(bench_octree ${CMAKE_SOURCE_DIR}/tests/bench/bench_octree.cpp)
  target_link_libraries(bench_octree PRIVATE terrain_semantic_octree benchmark::benchmark)
  set_target_properties(bench_octree PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  terrain_set_warnings(bench_octree)
endif()
