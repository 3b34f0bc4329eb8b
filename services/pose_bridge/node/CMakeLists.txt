# terrain_pose_bridge_node: the DDS side of the pose bridge (topics <-> library calls).
add_library(terrain_pose_bridge_node src/pose_bridge_node.cpp)
target_include_directories(terrain_pose_bridge_node PUBLIC include)
target_link_libraries(terrain_pose_bridge_node
  PUBLIC terrain_pose_bridge terrain_pose_bridge_service_proto terrain_transport terrain_service
  PRIVATE terrain_core)
terrain_set_warnings(terrain_pose_bridge_node)
