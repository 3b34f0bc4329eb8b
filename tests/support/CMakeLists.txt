# terrain_test_support: child processes and test environment for multi-process tests.
add_library(terrain_test_support src/process.cpp)
target_include_directories(terrain_test_support PUBLIC include)
target_link_libraries(terrain_test_support PUBLIC Threads::Threads)
terrain_set_warnings(terrain_test_support)

# terrain_test_samples: seeded random samples of every wire type.
add_library(terrain_test_samples src/random_samples.cpp)
target_include_directories(terrain_test_samples PUBLIC include)
target_link_libraries(terrain_test_samples PUBLIC terrain_idl)
terrain_set_warnings(terrain_test_samples)

# terrain_test_files: scratch directories and text files of tests (no other dependency).
add_library(terrain_test_files src/files.cpp)
target_include_directories(terrain_test_files PUBLIC include)
target_link_libraries(terrain_test_files PUBLIC GTest::gtest)
terrain_set_warnings(terrain_test_files)

# terrain_test_octree_messages: the octree node tests' dataset, wire messages and reference map.
add_library(terrain_test_octree_messages src/octree_messages.cpp)
target_include_directories(terrain_test_octree_messages PUBLIC include)
target_link_libraries(terrain_test_octree_messages
  PUBLIC terrain_octree terrain_idl Eigen3::Eigen GTest::gtest
  PRIVATE terrain_test_support terrain_octree_node terrain_ingest_node terrain_dataset)
terrain_set_warnings(terrain_test_octree_messages)

# terrain_test_grid_samples: the grid node tests' voxel columns, tiles and exact comparisons.
add_library(terrain_test_grid_samples src/grid_samples.cpp)
target_include_directories(terrain_test_grid_samples PUBLIC include)
target_link_libraries(terrain_test_grid_samples
  PUBLIC terrain_grid_server terrain_elevation_grid terrain_map_types GTest::gtest)
terrain_set_warnings(terrain_test_grid_samples)

# terrain_test_classifier_samples: the classifier node tests' model, map and label comparison.
add_library(terrain_test_classifier_samples src/classifier_samples.cpp)
target_include_directories(terrain_test_classifier_samples PUBLIC include)
target_link_libraries(terrain_test_classifier_samples
  PUBLIC terrain_classifier terrain_classifier_node terrain_idl GTest::gtest)
terrain_set_warnings(terrain_test_classifier_samples)

# terrain_test_planner_samples: the planner node tests' map.
add_library(terrain_test_planner_samples src/planner_samples.cpp)
target_include_directories(terrain_test_planner_samples PUBLIC include)
target_link_libraries(terrain_test_planner_samples PUBLIC terrain_elevation_grid PRIVATE terrain_classes)
terrain_set_warnings(terrain_test_planner_samples)

# terrain_test_foxglove_client: a real Foxglove WebSocket protocol client (websocketpp) for the
# foxglove bridge tests.
find_package(Boost 1.74 REQUIRED COMPONENTS system)
add_library(terrain_test_foxglove_client src/foxglove_client.cpp)
target_include_directories(terrain_test_foxglove_client PUBLIC include)
target_link_libraries(terrain_test_foxglove_client
  PUBLIC nlohmann_json::nlohmann_json PRIVATE Boost::system Threads::Threads)
terrain_set_warnings(terrain_test_foxglove_client)

# terrain_test_sanitizer: header only, whether the test binary runs under AddressSanitizer.
add_library(terrain_test_sanitizer INTERFACE)
target_include_directories(terrain_test_sanitizer INTERFACE include)
