# Multi-process tests over real DDS. Each binary gets a DDS domain of its own (50..199).
# Domains here: transport_test 50, pose_bridge_node_test 52, ingest_pose_test 53, security_test 150,
# service_test 54 (tests/unit),
# pipeline_replay_test 158, launcher_test 160, robot_workstation_test 165, fault_injection_test 175,
# disk_full_test 170, moving_world_test 180, foxglove_operator_test 132
# (services/*/CMakeLists.txt: octree 60, classifier 70, grid 80, planner 90, recorder 120).
add_executable(terrain-dds-peer dds_peer.cpp)
target_link_libraries(terrain-dds-peer PRIVATE terrain_transport terrain_service terrain_core)
terrain_set_warnings(terrain-dds-peer)
set_target_properties(terrain-dds-peer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)

terrain_add_gtest(transport_test SOURCES transport_test.cpp
  DEPS terrain_transport terrain_test_support terrain_test_samples
  DOMAIN 50 TIMEOUT 300 LABELS dds)
add_dependencies(transport_test terrain-dds-peer terrain)

terrain_add_gtest(cli_test SOURCES cli_test.cpp DEPS terrain_test_support terrain_test_files)
add_dependencies(cli_test terrain)

terrain_add_gtest(pose_bridge_node_test SOURCES pose_bridge_node_test.cpp
  DEPS terrain_transport terrain_test_support Eigen3::Eigen
  DOMAIN 52 TIMEOUT 300 LABELS dds)
add_dependencies(pose_bridge_node_test terrain-pose-bridge)

terrain_add_gtest(ingest_pose_test SOURCES ingest_pose_test.cpp
  DEPS terrain_transport terrain_test_support Eigen3::Eigen
  DOMAIN 53 TIMEOUT 600 LABELS dds)
add_dependencies(ingest_pose_test terrain terrain-ingest terrain-pose-bridge)

# Record a live run of the mapping pipeline, replay it twice into fresh stages: the same map
# (content digests) every time.
terrain_add_gtest(pipeline_replay_test SOURCES pipeline_replay_test.cpp
  DEPS terrain_transport terrain_test_support nlohmann_json::nlohmann_json
  DOMAIN 158 TIMEOUT 900 LABELS dds)
add_dependencies(pipeline_replay_test terrain terrain-ingest terrain-pose-bridge terrain-octree
  terrain-classifier terrain-grid terrain-recorder)

# Every service SIGKILLed in turn mid-run and restarted: the map and plan of an undisturbed
# run.
terrain_add_gtest(fault_injection_test SOURCES fault_injection_test.cpp
  DEPS terrain_transport terrain_test_support nlohmann_json::nlohmann_json
  DOMAIN 175 TIMEOUT 900 LABELS dds)
add_dependencies(fault_injection_test terrain terrain-ingest terrain-pose-bridge terrain-octree
  terrain-classifier terrain-grid terrain-planner)

# A person blocks the only gap of a wall, then leaves: free space clears the ghost, the grid
# follows and the planner's watched request (--replan) goes through the gap.
terrain_add_gtest(moving_world_test SOURCES moving_world_test.cpp
  DEPS terrain_transport terrain_test_support terrain_raster terrain_idl nlohmann_json::nlohmann_json
  DOMAIN 180 TIMEOUT 900 LABELS dds)
add_dependencies(moving_world_test terrain terrain-ingest terrain-pose-bridge terrain-octree
  terrain-classifier terrain-grid terrain-planner terrain-plan-check)
# Its six services and simulator load both cores: not next to transport_test's timing-bound
# reader-restart check (which missed a live writer twice when the two overlapped).
set_tests_properties(moving_world_test transport_test PROPERTIES RESOURCE_LOCK both_cores_busy)

# deploy/terrain-launch: start, restart a killed service, stop; bad launch files.
terrain_add_gtest(launcher_test SOURCES launcher_test.cpp
  DEPS terrain_transport terrain_test_support
  DOMAIN 160 TIMEOUT 300 LABELS dds)
add_dependencies(launcher_test terrain-grid terrain-planner terrain-classifier terrain-octree terrain-discovery-server
  terrain-ingest terrain-pose-bridge)

# DDS Security between robot and workstation (deploy/security/make-security.sh): secured
# peers exchange frames, poses and plans; participants without valid credentials, with forged
# permissions or with the robot's credentials get nothing through.
add_executable(terrain-security-peer security_peer.cpp)
target_link_libraries(terrain-security-peer PRIVATE terrain_transport terrain_core)
terrain_set_warnings(terrain-security-peer)
set_target_properties(terrain-security-peer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
terrain_add_gtest(security_test SOURCES security_test.cpp
  DEPS terrain_transport terrain_test_support terrain_test_files
  DOMAIN 150 TIMEOUT 180 LABELS dds)
add_dependencies(security_test terrain-security-peer terrain-pose-bridge)

# A full disk while snapshotting (octree, grid) or recording (terrain-recorder): clear errors,
# the previous snapshot / the data before the error kept. Mounts small tmpfs file
# systems, so the tmpfs cases need root (CI runs as root) and skip otherwise.
terrain_add_gtest(disk_full_test SOURCES disk_full_test.cpp
  DEPS terrain_octree_map_io terrain_octree terrain_grid_server terrain_mcap terrain_transport
       terrain_test_support terrain_core
  DOMAIN 170 TIMEOUT 300 LABELS "dds;disk")
add_dependencies(disk_full_test terrain terrain-recorder terrain-recorder-peer)

# cmake --install into a fresh prefix; the installed executables find every resource there and
# none holds the source tree's path (tests/integration/install_test.sh). DOMAIN 185.
add_test(NAME install_test
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR})
set_tests_properties(install_test PROPERTIES TIMEOUT 300
  ENVIRONMENT "TERRAIN_DDS_DOMAIN=185;TEST_TMPDIR=${CMAKE_BINARY_DIR}/test_tmp")

# terrain-foxglove-bridge on a real pipeline (the services of deploy/launch/single_host.json on a
# 5 m campus walk), checked with Foxglove's client library @foxglove/ws-protocol in node and the
# operator page in headless Chromium (puppeteer-core; npm packages of foxglove_node/, installed
# into build/test_tmp/foxglove_node on the first run). Screenshots: build/test_tmp/foxglove_operator_test.
add_test(NAME foxglove_operator_test
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/foxglove_operator_test.sh ${CMAKE_BINARY_DIR})
set_tests_properties(foxglove_operator_test PROPERTIES
  TIMEOUT 400
  LABELS "dds"
  ENVIRONMENT "TERRAIN_DDS_DOMAIN=132;TEST_TMPDIR=${CMAKE_BINARY_DIR}/test_tmp/foxglove_operator_test")
