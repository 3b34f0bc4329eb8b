# terrain_planner: the upper tier — coarse cost map, A* with terrain-class costs (eq. 11),
# the learned transition-feasibility predictor. No DDS.
terrain_add_proto_library(terrain_planner_proto
  PROTOS planner_options.proto
  DEPS terrain_config_proto)

add_library(terrain_planner
  src/cost_map.cpp
  src/feasibility.cpp
  src/astar.cpp
  src/planning_session.cpp)
target_include_directories(terrain_planner PUBLIC include)
target_link_libraries(terrain_planner
  PUBLIC terrain_planner_proto terrain_rrt terrain_rrt_proto terrain_elevation_grid terrain_robot terrain_classes Eigen3::Eigen
  PRIVATE nlohmann_json::nlohmann_json)
terrain_set_warnings(terrain_planner)
