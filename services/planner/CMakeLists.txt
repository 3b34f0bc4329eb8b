# planner: coarse semantic A* (lib/) guiding RRT-Connect over the 24-D hexapod state (rrt/).
add_subdirectory(lib)
add_subdirectory(rrt)

terrain_add_proto_library(terrain_planner_service_proto
  PROTOS planner_service_options.proto
  DEPS terrain_planner_proto terrain_rrt_proto terrain_elevation_grid_proto terrain_transport_proto
       terrain_config_proto)
add_subdirectory(node)

add_executable(terrain-planner main.cpp)
target_link_libraries(terrain-planner PRIVATE terrain_planner_node terrain_grid_client terrain_service terrain_core)
terrain_set_warnings(terrain-planner)

if(TERRAIN_BUILD_TESTS)
  terrain_add_gtest(planner_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/planner_test.cpp
    DEPS terrain_planner terrain_robot terrain_plan_check terrain_sim terrain_elevation_grid_io
         terrain_planner_service_proto terrain_config terrain_core terrain_test_sanitizer TIMEOUT 300 LABELS asan)
endif()
if(TERRAIN_BUILD_BENCHMARKS)
  add_executable(bench_astar ${CMAKE_SOURCE_DIR}/tests/bench/bench_astar.cpp)
  target_link_libraries(bench_astar PRIVATE terrain_planner benchmark::benchmark)
  set_target_properties(bench_astar PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  terrain_set_warnings(bench_astar)
endif()

if(TERRAIN_BUILD_TESTS)
  terrain_add_gtest(planner_node_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/integration/planner_node_test.cpp
    DEPS terrain_grid_server terrain_elevation_grid terrain_elevation_grid_io terrain_classes terrain_test_support
         terrain_planner_node terrain_transport nlohmann_json::nlohmann_json
         terrain_test_planner_samples
    DOMAIN 90 TIMEOUT 600 LABELS dds)
  add_dependencies(planner_node_test terrain terrain-grid terrain-planner terrain-plan-check)
endif()
