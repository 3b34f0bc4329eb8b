# Benchmarks: executables in build/bin that print JSON (or Google Benchmark output).
# Stage libraries register their own benchmarks from their CMakeLists.
add_executable(bench_dds bench_dds.cpp)
target_link_libraries(bench_dds PRIVATE terrain_transport terrain_core terrain_test_support)
terrain_set_warnings(bench_dds)
add_dependencies(bench_dds terrain-dds-peer)

# Serialisation of the IDL types against memcpy of their bytes (issue 22).
add_executable(bench_wire bench_wire.cpp)
target_link_libraries(bench_wire PRIVATE terrain_idl terrain_core nlohmann_json::nlohmann_json)
terrain_set_warnings(bench_wire)

# The live operator view: terrain-foxglove-bridge's latency (against a plain DDS reader), CPU
# with 1 and 10 clients, and memory with a client that never reads (services/foxglove_bridge/README.md).
add_executable(bench_foxglove_bridge bench_foxglove_bridge.cpp)
target_link_libraries(bench_foxglove_bridge PRIVATE
  terrain_transport terrain_core terrain_test_support terrain_test_foxglove_client
  terrain_foxglove_schemas_proto)
terrain_set_warnings(bench_foxglove_bridge)
add_dependencies(bench_foxglove_bridge terrain-foxglove-bridge)
