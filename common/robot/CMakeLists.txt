terrain_add_proto_library(terrain_robot_proto
  PROTOS robot_description.proto
  DEPS terrain_config_proto)

# terrain_robot: hexapod description (deploy/robots/*.pbtxt) and leg kinematics.
add_library(terrain_robot src/robot.cpp)
target_include_directories(terrain_robot PUBLIC include)
target_link_libraries(terrain_robot PUBLIC terrain_robot_proto Eigen3::Eigen PRIVATE terrain_config)
terrain_set_warnings(terrain_robot)

if(TERRAIN_BUILD_TESTS)
  terrain_add_gtest(robot_test SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/robot_test.cpp
    DEPS terrain_robot terrain_config terrain_core LABELS asan)
endif()
