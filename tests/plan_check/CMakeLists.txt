# terrain_plan_check: the independent plan checker and its executable
# terrain-plan-check. It must share no code with the planner: it links the grid model, the
# raster format, the robot description proto and config loading, and JSON - never
# terrain_rrt, terrain_planner or terrain_robot (whose kinematics it re-implements).
add_library(terrain_plan_check
  src/leg_ik.cpp
  src/plan_checker.cpp
  src/plan_json.cpp)
target_include_directories(terrain_plan_check PUBLIC include)
target_link_libraries(terrain_plan_check
  PUBLIC terrain_robot_proto terrain_elevation_grid terrain_raster Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json)
terrain_set_warnings(terrain_plan_check)

add_executable(terrain-plan-check main.cpp)
target_link_libraries(terrain-plan-check PRIVATE terrain_plan_check terrain_config terrain_core)
set_target_properties(terrain-plan-check PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
terrain_set_warnings(terrain-plan-check)

if(TERRAIN_BUILD_TESTS)
  # Corrupts real plans of the planner on a simulator grid (so it links the planner and the
  # simulator; the checker library itself does not) and runs terrain-plan-check on JSON plans.
  terrain_add_gtest(plan_check_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/plan_check_test.cpp
    DEPS terrain_plan_check terrain_planner terrain_planner_service_proto terrain_rrt terrain_robot terrain_sim
         terrain_raster terrain_config terrain_core
         terrain_elevation_grid_io terrain_test_support terrain_test_sanitizer nlohmann_json::nlohmann_json
    TIMEOUT 900 LABELS asan SHARDS 4)  # 341 s in all under the CI's AddressSanitizer stage (2 shards: 227 + 114 s), 10 s in Release
  target_include_directories(plan_check_test PRIVATE ${CMAKE_SOURCE_DIR}/tests/unit)
  add_dependencies(plan_check_test terrain-plan-check)
endif()
