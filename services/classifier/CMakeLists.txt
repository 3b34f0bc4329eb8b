# classifier: terrain classification of octree blocks. lib/ is the pure library
# (no DDS), node/ the DDS node (conversions, shard arithmetic, replicas), main.cpp the
# terrain-classifier service.
add_subdirectory(lib)

terrain_add_proto_library(terrain_classifier_service_proto
  PROTOS classifier_service_options.proto
  DEPS terrain_classifier_proto terrain_transport_proto terrain_config_proto)
add_subdirectory(node)

add_executable(terrain-classifier main.cpp)
target_link_libraries(terrain-classifier PRIVATE terrain_classifier_node terrain_service terrain_core)
terrain_set_warnings(terrain-classifier)

if(TERRAIN_BUILD_TESTS)
  find_package(nlohmann_json 3 REQUIRED)
  terrain_add_gtest(classifier_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/classifier_test.cpp
    DEPS terrain_classifier terrain_classes terrain_core terrain_test_files ${OpenCV_LIBS}
    TIMEOUT 120 LABELS asan)

  # Wire conversions and shard arithmetic of the node (no DDS traffic).
  terrain_add_gtest(classifier_node_unit_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/classifier_node_unit_test.cpp
    DEPS terrain_classifier_node terrain_octree_node terrain_core
    TIMEOUT 120 LABELS asan)

  # terrain train / eval / classify end to end on small simulator maps: the service-path
  # protocol, calibration, refused bad input (no ground truth, another catalogue, NaN features).
  terrain_add_gtest(classifier_cli_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/classifier_cli_test.cpp
    DEPS terrain_octree_map_io terrain_test_support nlohmann_json::nlohmann_json
    TIMEOUT 600)
  add_dependencies(classifier_cli_test terrain)

  # terrain-classifier as separate processes over real DDS: one replica, two replicas, the
  # take-over of a killed replica's shards, the content filter (DOMAIN 70).
  terrain_add_gtest(classifier_node_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/integration/classifier_node_test.cpp
    DEPS terrain_classifier_node terrain_transport terrain_test_support terrain_core
         terrain_test_classifier_samples
    DOMAIN 70 TIMEOUT 600 LABELS dds)
  add_dependencies(classifier_node_test terrain-classifier)
endif()

if(TERRAIN_BUILD_BENCHMARKS)
  add_executable(bench_classifier ${CMAKE_SOURCE_DIR}/tests/bench/bench_classifier.cpp)
  target_link_libraries(bench_classifier PRIVATE terrain_classifier terrain_core benchmark::benchmark)
  set_target_properties(bench_classifier PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  terrain_set_warnings(bench_classifier)

  # Blocks/s of terrain-classifier processes over DDS with 1 and 2 replicas (JSON).
  find_package(nlohmann_json 3 REQUIRED)
  add_executable(bench_classifier_replicas ${CMAKE_SOURCE_DIR}/tests/bench/bench_classifier_replicas.cpp)
  target_link_libraries(bench_classifier_replicas PRIVATE terrain_classifier_node terrain_transport
    terrain_test_support terrain_core nlohmann_json::nlohmann_json)
  set_target_properties(bench_classifier_replicas PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  terrain_set_warnings(bench_classifier_replicas)
  add_dependencies(bench_classifier_replicas terrain-classifier)
endif()
