# classifier: terrain classification of octree blocks (issue 6). lib/ is the pure library
# (no DDS); the node and the service executable are added on top of it.
add_subdirectory(lib)

if(TERRAIN_BUILD_TESTS)
  terrain_add_gtest(classifier_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/classifier_test.cpp
    DEPS terrain_classifier terrain_classes terrain_core ${OpenCV_LIBS}
    TIMEOUT 120)
endif()

if(TERRAIN_BUILD_BENCHMARKS)
  add_executable(bench_classifier ${CMAKE_SOURCE_DIR}/tests/bench/bench_classifier.cpp)
  target_link_libraries(bench_classifier PRIVATE terrain_classifier terrain_core benchmark::benchmark)
  set_target_properties(bench_classifier PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  terrain_set_warnings(bench_classifier)
endif()
