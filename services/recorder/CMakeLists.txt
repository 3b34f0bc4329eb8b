# terrain-recorder: record / replay of the DDS traffic in MCAP (services/recorder/README.md).
terrain_add_proto_library(terrain_recorder_proto
  PROTOS recorder_options.proto
  DEPS terrain_config_proto terrain_transport_proto)

# Pure library (no DDS): queue + writer thread, splitting, replay pacing, info.
add_library(terrain_recorder
  lib/src/recording.cpp
  lib/src/topic_filter.cpp
  lib/src/replay_clock.cpp
  lib/src/bag_info.cpp
  lib/src/convert.cpp)
target_include_directories(terrain_recorder PUBLIC lib/include)
target_link_libraries(terrain_recorder PUBLIC terrain_mcap Threads::Threads)
terrain_set_warnings(terrain_recorder)

# The Foxglove channels (record --foxglove, convert): recorded CDR samples -> Foxglove's protobuf
# schemas with the bridge library's conversions. Decodes with the generated types; no participant.
add_library(terrain_recorder_foxglove foxglove/src/foxglove_channels.cpp)
target_include_directories(terrain_recorder_foxglove PUBLIC foxglove/include)
target_link_libraries(terrain_recorder_foxglove
  PUBLIC terrain_recorder terrain_foxglove_bridge
  PRIVATE terrain_foxglove_wire terrain_grid_client terrain_transport terrain_idl terrain_core)
terrain_set_warnings(terrain_recorder_foxglove)

# Thin DDS node: raw subscribers / publishers per topic.
add_library(terrain_recorder_node
  node/src/recorder_node.cpp
  node/src/replayer_node.cpp)
target_include_directories(terrain_recorder_node PUBLIC node/include)
target_link_libraries(terrain_recorder_node PUBLIC terrain_recorder terrain_transport PRIVATE terrain_core)
terrain_set_warnings(terrain_recorder_node)

add_executable(terrain-recorder main.cpp)
target_link_libraries(terrain-recorder PRIVATE
  terrain_recorder_node terrain_recorder_foxglove terrain_recorder_proto terrain_service terrain_config
  terrain_core)
terrain_set_warnings(terrain-recorder)

if(TERRAIN_BUILD_TESTS)
  # Second process of the recorder tests: publishes seeded samples on the real topics.
  add_executable(terrain-recorder-peer ${CMAKE_SOURCE_DIR}/tests/integration/recorder_peer.cpp)
  target_link_libraries(terrain-recorder-peer PRIVATE terrain_transport terrain_test_samples terrain_core)
  terrain_set_warnings(terrain-recorder-peer)
  set_target_properties(terrain-recorder-peer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)

  # DDS domains 120-129 belong to the recorder tests.
  terrain_add_gtest(recorder_test SOURCES ${CMAKE_SOURCE_DIR}/tests/integration/recorder_test.cpp
    DEPS terrain_recorder_node terrain_transport terrain_test_support terrain_test_samples
    DOMAIN 120 TIMEOUT 600 LABELS dds)
  add_dependencies(recorder_test terrain-recorder terrain-recorder-peer)
  set_property(TEST recorder_test APPEND PROPERTY ENVIRONMENT
    "TERRAIN_MCAP_NODE_DIR=${CMAKE_BINARY_DIR}/mcap_node")

  # The Foxglove channels (record --foxglove, convert, replay ignoring them, the MCAP project's
  # reader + protobufjs): DDS domains 135-137.
  terrain_add_gtest(recorder_foxglove_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/integration/recorder_foxglove_test.cpp
    DEPS terrain_recorder terrain_foxglove_schemas_proto terrain_mcap terrain_transport terrain_test_support
      terrain_test_samples nlohmann_json::nlohmann_json
    DOMAIN 135 TIMEOUT 300 LABELS dds)
  add_dependencies(recorder_foxglove_test terrain-recorder terrain-recorder-peer)
  set_property(TEST recorder_foxglove_test APPEND PROPERTY ENVIRONMENT
    "TERRAIN_MCAP_NODE_DIR=${CMAKE_BINARY_DIR}/mcap_node")
  # One npm install at a time into build/mcap_node.
  set_property(TEST recorder_test recorder_foxglove_test APPEND PROPERTY RESOURCE_LOCK mcap_node)
endif()

if(TERRAIN_BUILD_BENCHMARKS)
  add_executable(bench_recorder ${CMAKE_SOURCE_DIR}/tests/bench/bench_recorder.cpp)
  target_link_libraries(bench_recorder PRIVATE
    terrain_recorder_node terrain_transport terrain_test_support terrain_test_samples terrain_core)
  terrain_set_warnings(bench_recorder)
  add_dependencies(bench_recorder terrain-recorder-peer)
endif()
