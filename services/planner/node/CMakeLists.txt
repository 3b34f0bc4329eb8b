# terrain_planner_node: plan requests / results over DDS around the planning session.
add_library(terrain_planner_node
  src/conversions.cpp
  src/planner_node.cpp
  src/tile_watch.cpp)
target_include_directories(terrain_planner_node PUBLIC include)
target_link_libraries(terrain_planner_node
  PUBLIC terrain_planner terrain_planner_service_proto terrain_transport terrain_service terrain_idl
  PRIVATE terrain_core)
terrain_set_warnings(terrain_planner_node)
