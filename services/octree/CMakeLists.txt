# semantic_octree: OctoMap voxels with colour / elevation statistics, ground plane,
# classification blocks. lib/ is the pure library (no DDS), map_io/ the files of a
# map directory (`terrain map` output and its reader API), node/ the DDS node, main.cpp the
# terrain-octree service.
add_subdirectory(lib)
add_subdirectory(map_io)

terrain_add_proto_library(terrain_octree_service_proto
  PROTOS octree_service_options.proto
  DEPS terrain_octree_proto terrain_transport_proto terrain_config_proto)
add_subdirectory(node)

add_executable(terrain-octree main.cpp)
target_link_libraries(terrain-octree PRIVATE terrain_octree_node terrain_service terrain_core)
terrain_set_warnings(terrain-octree)

if(TERRAIN_BUILD_TESTS)
  terrain_add_gtest(semantic_octree_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/semantic_octree_test.cpp
    DEPS terrain_octree terrain_core terrain_test_files ${OpenCV_LIBS}
    TIMEOUT 120 LABELS asan)
  target_compile_definitions(semantic_octree_test PRIVATE
    TERRAIN_SOURCE_DIR_DEFAULT="${CMAKE_SOURCE_DIR}")

  # Converters library <-> wire types, and the map-directory files (no DDS traffic).
  # Free space by projection on analytically rendered frames (moving obstacle, noise, bad input).
  terrain_add_gtest(octree_free_space_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/octree_free_space_test.cpp
    DEPS terrain_octree terrain_test_files TIMEOUT 300)

  # Per-frame colour normalisation (colour_normalisation): tinted frames, NONE, bad options.
  terrain_add_gtest(octree_colour_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/octree_colour_test.cpp
    DEPS terrain_octree TIMEOUT 60 LABELS asan)

  # Incremental extraction (cached block features and column voxels) against a fresh full
  # extraction after every change of the map.
  terrain_add_gtest(octree_incremental_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/octree_incremental_test.cpp
    DEPS terrain_octree TIMEOUT 120 LABELS asan)

  # Ghosts of people who walked away, through the octree and grid libraries on a simulator walk.
  terrain_add_gtest(octree_ghosts_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/octree_ghosts_test.cpp
    DEPS terrain_octree terrain_sim terrain_dataset terrain_grid_server terrain_elevation_grid
         terrain_raster
    TIMEOUT 600)

  terrain_add_gtest(octree_conversions_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/octree_conversions_test.cpp
    DEPS terrain_octree_node terrain_octree_map_io terrain_core
    TIMEOUT 120 LABELS asan)

  # `terrain map` on a simulator dataset and on the real frames in tests/data.
  terrain_add_gtest(terrain_map_cli_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/terrain_map_cli_test.cpp
    DEPS terrain_octree_map_io terrain_octree terrain_dataset terrain_test_support
      nlohmann_json::nlohmann_json
    TIMEOUT 600)
  add_dependencies(terrain_map_cli_test terrain)

  # terrain-octree as a separate process over real DDS (DOMAIN 60).
  terrain_add_gtest(octree_node_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/integration/octree_node_test.cpp
    DEPS terrain_octree_node terrain_ingest_node terrain_dataset terrain_transport terrain_test_support
         terrain_test_octree_messages
    DOMAIN 60 TIMEOUT 600 LABELS dds)
  add_dependencies(octree_node_test terrain-octree terrain)
endif()

if(TERRAIN_BUILD_BENCHMARKS)
  add_executable(bench_octree ${CMAKE_SOURCE_DIR}/tests/bench/bench_octree.cpp)
  target_link_libraries(bench_octree PRIVATE terrain_octree benchmark::benchmark)
  set_target_properties(bench_octree PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  terrain_set_warnings(bench_octree)

  # Where a grid's cell labels lose against its block labels (README, "Voxel labels").
  add_executable(bench_label_loss ${CMAKE_SOURCE_DIR}/tests/bench/bench_label_loss.cpp)
  target_link_libraries(bench_label_loss PRIVATE terrain_octree_map_io terrain_octree terrain_raster
    terrain_config terrain_core)
  set_target_properties(bench_label_loss PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
  terrain_set_warnings(bench_label_loss)
endif()
