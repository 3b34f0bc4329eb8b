# terrain_octree: the semantic octree library. No DDS headers.
find_package(octomap REQUIRED)

terrain_add_proto_library(terrain_octree_proto
  PROTOS octree_options.proto map_snapshot.proto
  DEPS terrain_config_proto)

add_library(terrain_octree
  src/semantic_octree.cpp
  src/ground_plane.cpp
  src/free_space.cpp
  src/semantic_map.cpp
  src/block_features.cpp
  src/label_refinement.cpp
  src/colour_normalisation.cpp
  src/snapshot.cpp)
target_include_directories(terrain_octree PUBLIC include)
target_include_directories(terrain_octree SYSTEM PUBLIC ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(terrain_octree
  PUBLIC terrain_octree_proto terrain_map_types ${OCTOMAP_LIBRARIES} Eigen3::Eigen opencv_core
  PRIVATE terrain_core opencv_imgproc)
terrain_set_warnings(terrain_octree)
