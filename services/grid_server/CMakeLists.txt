# grid_server: the 1.5 cm elevation grid with labels from the octree's voxel columns, tiles over
# DDS, queries, pictures. lib/ is the pure library (no DDS), node/ the DDS node and the
# grid client, main.cpp the terrain-grid service. The grid model itself is common/elevation_grid.
add_subdirectory(lib)

terrain_add_proto_library(terrain_grid_service_proto
  PROTOS grid_service_options.proto
  DEPS terrain_elevation_grid_proto terrain_transport_proto terrain_config_proto)
add_subdirectory(node)

add_executable(terrain-grid main.cpp)
target_link_libraries(terrain-grid PRIVATE terrain_grid_server_node terrain_elevation_grid_io terrain_service terrain_core terrain_config)
terrain_set_warnings(terrain-grid)

if(TERRAIN_BUILD_TESTS)
  # Column store, conversions, snapshots, client-side tile handling (no DDS traffic).
  terrain_add_gtest(grid_server_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/grid_server_test.cpp
    DEPS terrain_grid_server terrain_grid_server_node terrain_grid_client terrain_raster
    TIMEOUT 120 LABELS asan)

  # Ground truth: terrain sim -> terrain map -> terrain grid --map vs gt/height.tiff, classes.png;
  # terrain grid --octomap on real OctoMaps; terrain render.
  terrain_add_gtest(grid_cli_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/grid_cli_test.cpp
    DEPS terrain_grid_server terrain_raster terrain_test_support
    TIMEOUT 900)
  add_dependencies(grid_cli_test terrain)

  # terrain-grid as a separate process over real DDS (DOMAIN 80): late joiner, queries,
  # out-of-order / duplicated tiles.
  terrain_add_gtest(grid_node_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/integration/grid_node_test.cpp
    DEPS terrain_grid_client terrain_transport terrain_test_support terrain_test_grid_samples
    DOMAIN 80 TIMEOUT 600 LABELS dds)
  add_dependencies(grid_node_test terrain-grid)
endif()
