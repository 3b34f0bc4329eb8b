# build/bin/terrain: the umbrella command-line tool for offline work.
add_executable(terrain
  src/main.cpp
  src/cmd_config.cpp
  src/cmd_topics.cpp
  src/cmd_status.cpp
  src/pose_argument.cpp)
target_link_libraries(terrain PRIVATE
  terrain_core terrain_config terrain_transport terrain_transport_proto terrain_config_proto
  terrain_robot_proto terrain_service)
terrain_set_warnings(terrain)

# terrain latency: the pipeline's per-stage latency, live (common/latency).
target_sources(terrain PRIVATE src/cmd_latency.cpp)
target_link_libraries(terrain PRIVATE terrain_latency_probe)

# terrain ate: trajectory evaluation (services/pose_bridge).
target_sources(terrain PRIVATE src/cmd_ate.cpp)
target_link_libraries(terrain PRIVATE terrain_pose_bridge nlohmann_json::nlohmann_json)

# terrain plan: the two-tier planner on a grid directory (services/planner).
target_sources(terrain PRIVATE src/cmd_plan.cpp)
target_link_libraries(terrain PRIVATE terrain_planner terrain_planner_service_proto terrain_elevation_grid_io terrain_raster)

# terrain sim: simulated RGB-D datasets (services/ingest/lib).
target_sources(terrain PRIVATE src/cmd_sim.cpp)
target_link_libraries(terrain PRIVATE terrain_sim terrain_sim_proto)

# terrain map: offline semantic octree of a dataset (services/octree).
target_sources(terrain PRIVATE src/cmd_map.cpp)
target_link_libraries(terrain PRIVATE terrain_octree terrain_octree_map_io terrain_dataset
  terrain_pose_bridge opencv_core nlohmann_json::nlohmann_json)

# terrain grid / render: the elevation grid offline and its pictures (services/grid_server).
target_sources(terrain PRIVATE src/cmd_grid.cpp src/cmd_render.cpp src/cmd_digest.cpp)
target_link_libraries(terrain PRIVATE terrain_grid_server terrain_grid_service_proto terrain_elevation_grid_io
  terrain_raster terrain_robot terrain_robot_proto terrain_octree terrain_octree_map_io)

# terrain train / classify / eval: the terrain classifier offline (services/classifier).
target_sources(terrain PRIVATE src/cmd_train.cpp src/cmd_classify.cpp src/cmd_eval.cpp
  src/classifier_maps.cpp)
target_link_libraries(terrain PRIVATE terrain_classifier terrain_classifier_proto terrain_classes
  terrain_octree_map_io terrain_octree nlohmann_json::nlohmann_json)

# terrain request: a DDS client of terrain-planner (services/planner/node).
target_sources(terrain PRIVATE src/cmd_request.cpp)
target_link_libraries(terrain PRIVATE terrain_planner_node)

# terrain compare: grid vs ground truth (raster exchange folders).
target_sources(terrain PRIVATE src/cmd_compare.cpp)
