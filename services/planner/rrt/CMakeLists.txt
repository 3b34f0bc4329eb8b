# terrain_rrt: the lower planning tier — legged EXTEND (footholds, posture,
# stability, FCL clearance, leg swings), RRT-Connect over the full 24-D state as an OMPL
# Planner, and the guided-RRT driver (Algorithm 3). Pure library, no DDS.
find_package(ompl REQUIRED)   # Debian libompl-dev: OMPL_INCLUDE_DIRS / OMPL_LIBRARIES (no target)
find_package(fcl 0.7 REQUIRED) # imported target fcl

terrain_add_proto_library(terrain_rrt_proto
  PROTOS rrt_options.proto
  DEPS terrain_config_proto)

add_library(terrain_rrt
  src/terrain_model.cpp
  src/motion_model.cpp
  src/rrt_connect.cpp
  src/guided_rrt.cpp)
target_include_directories(terrain_rrt PUBLIC include)
target_include_directories(terrain_rrt SYSTEM PUBLIC ${OMPL_INCLUDE_DIRS})
target_link_libraries(terrain_rrt
  PUBLIC terrain_rrt_proto terrain_robot terrain_elevation_grid Eigen3::Eigen ${OMPL_LIBRARIES}
  PRIVATE fcl terrain_core)
terrain_set_warnings(terrain_rrt)

if(TERRAIN_BUILD_TESTS)
  # terrain_plan_check (tests/plan_check) is the independent checker every plan passes.
  terrain_add_gtest(rrt_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/rrt_test.cpp
    DEPS terrain_rrt terrain_robot terrain_elevation_grid terrain_plan_check terrain_core
    TIMEOUT 180 LABELS asan)
endif()

if(TERRAIN_BUILD_BENCHMARKS)
  add_executable(bench_rrt ${CMAKE_SOURCE_DIR}/tests/bench/bench_rrt.cpp)
  target_include_directories(bench_rrt PRIVATE ${CMAKE_SOURCE_DIR}/tests/unit)
  target_link_libraries(bench_rrt PRIVATE terrain_rrt terrain_robot terrain_elevation_grid terrain_plan_check terrain_core
                        nlohmann_json::nlohmann_json)
  set_target_properties(bench_rrt PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  terrain_set_warnings(bench_rrt)
endif()
