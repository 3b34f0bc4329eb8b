# terrain_octree_node: the DDS side of the semantic octree (topics <-> library calls).
add_library(terrain_octree_node
  src/conversions.cpp
  src/octree_node.cpp)
target_include_directories(terrain_octree_node PUBLIC include)
target_link_libraries(terrain_octree_node
  PUBLIC terrain_octree terrain_octree_service_proto terrain_msg_conversions terrain_idl terrain_transport terrain_service
  PRIVATE terrain_core)
terrain_set_warnings(terrain_octree_node)
