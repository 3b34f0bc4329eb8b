# The DDS side of the grid stage. The IDL module terrain::grid and the grid library both define
# terrain::msg::grid::TileKey / GridTile, so the sources are split (see wire_data.h):
#   DDS side:     wire_conversions.cpp, grid_node.cpp, grid_client.cpp
#   library side: conversions.cpp, grid_core.cpp
# terrain_grid_client: tiles -> ElevationGrid and the query helper (the planner links this).
add_library(terrain_grid_client
  src/conversions.cpp
  src/wire_conversions.cpp
  src/grid_client.cpp
  src/map_announcement.cpp)
target_include_directories(terrain_grid_client PUBLIC include)
target_link_libraries(terrain_grid_client
  PUBLIC terrain_elevation_grid terrain_elevation_grid_proto terrain_idl terrain_transport
  PRIVATE terrain_grid_server terrain_service)
terrain_set_warnings(terrain_grid_client)

# terrain_grid_server_node: the terrain-grid node.
add_library(terrain_grid_server_node
  src/grid_core.cpp
  src/grid_node.cpp)
target_include_directories(terrain_grid_server_node PUBLIC include)
target_link_libraries(terrain_grid_server_node
  PUBLIC terrain_grid_client terrain_grid_service_proto terrain_transport terrain_service
  PRIVATE terrain_grid_server terrain_robot terrain_robot_proto terrain_config terrain_core)
terrain_set_warnings(terrain_grid_server_node)
