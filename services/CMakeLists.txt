# One folder per executable: the stage's pure algorithm library, its thin DDS node, main.cpp.
add_subdirectory(cli)
add_subdirectory(sensor_ingest)
add_subdirectory(classifier)
add_subdirectory(slam_pose_bridge)
add_subdirectory(semantic_octree)
add_subdirectory(grid_server)
add_subdirectory(planner)
add_subdirectory(recorder)
