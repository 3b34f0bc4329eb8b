# System tests: shell scripts over the built executables (need root for network namespaces;
# exit code 77 = skipped without it).
add_test(NAME robot_workstation_test
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/robot_workstation_test.sh ${CMAKE_BINARY_DIR})
set_tests_properties(robot_workstation_test PROPERTIES
  TIMEOUT 900
  SKIP_RETURN_CODE 77
  LABELS "dds;system"
  ENVIRONMENT "TERRAIN_DDS_DOMAIN=165;TEST_TMPDIR=${CMAKE_BINARY_DIR}/test_tmp/robot_workstation_test")
