# libFuzzer targets for every parser of outside input (tests/fuzz/README.md). Only with
# -DTERRAIN_FUZZ=ON (clang), which instruments every target of the build; tests/fuzz/run-fuzz.sh
# configures, builds (target terrain_fuzzers) and runs them.

# terrain_fuzz_support: scratch files, DDS payload decoding, source paths.
add_library(terrain_fuzz_support fuzz_support.cpp)
target_include_directories(terrain_fuzz_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(terrain_fuzz_support PUBLIC terrain_transport terrain_idl PRIVATE terrain_core)
target_compile_definitions(terrain_fuzz_support PRIVATE TERRAIN_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
terrain_set_warnings(terrain_fuzz_support)

# terrain_fuzz_plan_fixture: the planner on a tiny map, for the two plan targets.
add_library(terrain_fuzz_plan_fixture plan_fixture.cpp)
target_link_libraries(terrain_fuzz_plan_fixture
  PUBLIC terrain_planner terrain_classes terrain_elevation_grid
  PRIVATE terrain_fuzz_support terrain_planner_service_proto terrain_config terrain_robot)
terrain_set_warnings(terrain_fuzz_plan_fixture)

add_custom_target(terrain_fuzzers)

# terrain_add_fuzzer(<name> SOURCES ... DEPS ...): a libFuzzer executable in build/fuzz/.
function(terrain_add_fuzzer name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE terrain_fuzz_support ${ARG_DEPS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  terrain_set_warnings(${name})
  add_dependencies(terrain_fuzzers ${name})
endfunction()

terrain_add_fuzzer(tum_dataset_fuzzer SOURCES tum_dataset_fuzzer.cpp DEPS terrain_dataset)
terrain_add_fuzzer(trajectory_fuzzer SOURCES trajectory_fuzzer.cpp DEPS terrain_pose_bridge)
terrain_add_fuzzer(image_fuzzer SOURCES image_fuzzer.cpp DEPS terrain_dataset)
terrain_add_fuzzer(config_fuzzer SOURCES config_fuzzer.cpp
  DEPS terrain_config terrain_core terrain_transport terrain_dataset terrain_ingest_service_proto
       terrain_grid_server terrain_grid_service_proto terrain_pose_bridge
       terrain_pose_bridge_service_proto terrain_planner terrain_planner_service_proto
       terrain_octree terrain_octree_service_proto terrain_classifier_node
       terrain_classifier_service_proto terrain_recorder terrain_recorder_proto terrain_robot
       terrain_robot_proto)
terrain_add_fuzzer(mcap_fuzzer SOURCES mcap_fuzzer.cpp DEPS terrain_mcap)
terrain_add_fuzzer(dds_sensor_fuzzer SOURCES dds_sensor_fuzzer.cpp
  DEPS terrain_octree_node terrain_octree terrain_msg_conversions terrain_pose_bridge)
terrain_add_fuzzer(dds_blocks_fuzzer SOURCES dds_blocks_fuzzer.cpp
  DEPS terrain_classifier_node terrain_octree_node terrain_octree)
terrain_add_fuzzer(dds_grid_fuzzer SOURCES dds_grid_fuzzer.cpp
  DEPS terrain_grid_server_node terrain_grid_client terrain_grid_service_proto terrain_config
       terrain_elevation_grid)
terrain_add_fuzzer(dds_plan_fuzzer SOURCES dds_plan_fuzzer.cpp
  DEPS terrain_fuzz_plan_fixture terrain_planner_node)
terrain_add_fuzzer(plan_request_fuzzer SOURCES plan_request_fuzzer.cpp DEPS terrain_fuzz_plan_fixture)

# Writes the generated seed corpora (tests/fuzz/corpus/README.md); not a fuzzer.
add_executable(terrain_fuzz_make_seeds make_seeds.cpp)
target_link_libraries(terrain_fuzz_make_seeds PRIVATE terrain_fuzz_support terrain_test_samples
  terrain_dataset terrain_mcap opencv_core opencv_imgcodecs)
set_target_properties(terrain_fuzz_make_seeds PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
terrain_set_warnings(terrain_fuzz_make_seeds)
