# build/bin/terrain: the umbrella command-line tool for offline work.
add_executable(terrain
  src/main.cpp
  src/cmd_config.cpp
  src/cmd_topics.cpp
  src/cmd_status.cpp)
target_link_libraries(terrain PRIVATE
  terrain_core terrain_config terrain_transport terrain_transport_proto terrain_config_proto
  terrain_robot_proto)
terrain_set_warnings(terrain)

# terrain ate: trajectory evaluation (services/slam_pose_bridge).
target_sources(terrain PRIVATE src/cmd_ate.cpp)
target_link_libraries(terrain PRIVATE terrain_pose_bridge nlohmann_json::nlohmann_json)
