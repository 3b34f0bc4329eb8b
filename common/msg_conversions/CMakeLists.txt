# terrain_msg_conversions: the shared domain types of common/map_types <-> their wire types
# (idl/, terrain::msg), in grid_map's toMessage / fromMessage style. Every node and the CLI
# convert keys, planes, voxel columns, cameras and RGB-D frames through this one layer; the
# stage-specific wire types have their converters in services/<stage>/node.
add_library(terrain_msg_conversions src/map_types_conversions.cpp)
target_include_directories(terrain_msg_conversions PUBLIC include)
target_link_libraries(terrain_msg_conversions PUBLIC terrain_map_types terrain_idl)
terrain_set_warnings(terrain_msg_conversions)
