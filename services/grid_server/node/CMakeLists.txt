# The DDS side of the grid stage: converters between the grid library's types and the wire
# (conversions.h), the grid client the planner links, and the terrain-grid node.
# terrain_grid_client: tiles -> ElevationGrid and the query helper (the planner links this).
add_library(terrain_grid_client
  src/conversions.cpp
  src/grid_client.cpp
  src/map_announcement.cpp)
target_include_directories(terrain_grid_client PUBLIC include)
target_link_libraries(terrain_grid_client
  PUBLIC terrain_grid_server terrain_elevation_grid terrain_elevation_grid_proto
    terrain_msg_conversions terrain_idl terrain_transport
  PRIVATE terrain_service)
terrain_set_warnings(terrain_grid_client)

# terrain_grid_server_node: the terrain-grid node.
add_library(terrain_grid_server_node src/grid_node.cpp)
target_include_directories(terrain_grid_server_node PUBLIC include)
target_link_libraries(terrain_grid_server_node
  PUBLIC terrain_grid_client terrain_grid_server terrain_grid_service_proto terrain_transport
    terrain_service
  PRIVATE terrain_config terrain_core)
terrain_set_warnings(terrain_grid_server_node)
