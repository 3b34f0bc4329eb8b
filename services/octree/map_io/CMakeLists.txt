# terrain_octree_map_io: the files of a map directory (blocks.pb, ground_plane.json) and
# their reader API, for `terrain map` and the tools that read its output (`terrain train`).
find_package(nlohmann_json 3 REQUIRED)

terrain_add_proto_library(terrain_octree_block_file_proto
  PROTOS block_file.proto
  DEPS terrain_config_proto)

add_library(terrain_octree_map_io src/map_files.cpp)
target_include_directories(terrain_octree_map_io PUBLIC include)
target_link_libraries(terrain_octree_map_io
  PUBLIC terrain_octree
  PRIVATE terrain_octree_block_file_proto terrain_core nlohmann_json::nlohmann_json)
terrain_set_warnings(terrain_octree_map_io)
