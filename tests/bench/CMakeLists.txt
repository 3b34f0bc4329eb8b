# Benchmarks: executables in build/bin that print JSON (or Google Benchmark output).
# Stage libraries register their own benchmarks from their CMakeLists.
add_executable(bench_dds bench_dds.cpp)
target_link_libraries(bench_dds PRIVATE terrain_transport terrain_core terrain_test_support)
terrain_set_warnings(bench_dds)
add_dependencies(bench_dds terrain-dds-peer)

