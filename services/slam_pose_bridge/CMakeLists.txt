# slam_pose_bridge: camera poses from ORB-SLAM2 / TUM trajectories into the map frame.
add_subdirectory(lib)

if(TERRAIN_BUILD_TESTS)
  find_package(nlohmann_json 3 REQUIRED)
  terrain_add_gtest(pose_bridge_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/pose_bridge_test.cpp
    DEPS terrain_pose_bridge terrain_test_support nlohmann_json::nlohmann_json)
  # The CLI test runs the built `terrain ate`.
  add_dependencies(pose_bridge_test terrain)
endif()
