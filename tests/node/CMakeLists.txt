# Node unit tests: each service's node on a transport::InProcessBus (no network, no DDS domain,
# no sleeps; the test drives the node's Process()). The same nodes over Fast DDS, as separate
# processes, are tested in tests/integration.
terrain_add_gtest(classifier_node_inprocess_test SOURCES classifier_node_inprocess_test.cpp
  DEPS terrain_classifier_node terrain_classifier terrain_service terrain_transport
       terrain_test_classifier_samples)
terrain_add_gtest(octree_node_inprocess_test SOURCES octree_node_inprocess_test.cpp
  DEPS terrain_octree_node terrain_octree terrain_service terrain_transport
       terrain_test_octree_messages TIMEOUT 300)
add_dependencies(octree_node_inprocess_test terrain)  # `terrain sim` makes the dataset
terrain_add_gtest(grid_node_inprocess_test SOURCES grid_node_inprocess_test.cpp
  DEPS terrain_grid_server_node terrain_grid_client terrain_service terrain_transport
       terrain_test_grid_samples)
terrain_add_gtest(planner_node_inprocess_test SOURCES planner_node_inprocess_test.cpp
  DEPS terrain_planner_node terrain_planner terrain_planner_service_proto terrain_config
       terrain_robot terrain_service terrain_transport terrain_plan_check
       terrain_test_planner_samples TIMEOUT 300)
