# terrain_pose_bridge: trajectories (TUM / ORB-SLAM2 files, live line stream), timestamp
# association, the map frame of eq. 1, Umeyama alignment and ATE / RPE. No DDS.
terrain_add_proto_library(terrain_pose_bridge_proto
  PROTOS pose_bridge_options.proto
  DEPS terrain_config_proto)

add_library(terrain_pose_bridge
  src/trajectory.cpp
  src/trajectory_store.cpp
  src/map_frame.cpp
  src/alignment.cpp
  src/pose_bridge.cpp)
target_include_directories(terrain_pose_bridge PUBLIC include)
target_link_libraries(terrain_pose_bridge PUBLIC terrain_pose_bridge_proto Eigen3::Eigen)
terrain_set_warnings(terrain_pose_bridge)
