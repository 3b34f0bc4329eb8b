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

# terrain plan: the two-tier planner on a grid directory (services/planner).
target_sources(terrain PRIVATE src/cmd_plan.cpp)
target_link_libraries(terrain PRIVATE terrain_planner terrain_planner_service_proto terrain_elevation_grid_io terrain_raster)
target_compile_definitions(terrain PRIVATE TERRAIN_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# terrain sim: simulated RGB-D datasets (services/sensor_ingest/lib).
target_sources(terrain PRIVATE src/cmd_sim.cpp)
target_link_libraries(terrain PRIVATE terrain_sim terrain_sim_proto)
