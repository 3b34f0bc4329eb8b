# pose_bridge: camera poses from ORB-SLAM2 / TUM trajectories into the map frame.
add_subdirectory(lib)

terrain_add_proto_library(terrain_pose_bridge_service_proto
  PROTOS pose_bridge_service_options.proto
  DEPS terrain_pose_bridge_proto terrain_transport_proto terrain_config_proto)
add_subdirectory(node)

add_executable(terrain-pose-bridge main.cpp)
target_link_libraries(terrain-pose-bridge PRIVATE terrain_pose_bridge_node terrain_service terrain_core)
terrain_set_warnings(terrain-pose-bridge)

if(TERRAIN_BUILD_TESTS)
  find_package(nlohmann_json 3 REQUIRED)
  terrain_add_gtest(pose_bridge_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/pose_bridge_test.cpp
    DEPS terrain_pose_bridge terrain_test_support terrain_test_files nlohmann_json::nlohmann_json LABELS asan)
  # The CLI test runs the built `terrain ate`.
  add_dependencies(pose_bridge_test terrain)
endif()
