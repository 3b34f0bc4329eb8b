# ingest: RGB-D frames from a dataset directory or the built-in simulator (common/sim) onto
# terrain/frames. node/: frame sources and the publishing node; main.cpp: terrain-ingest.

terrain_add_proto_library(terrain_ingest_service_proto
  PROTOS ingest_service_options.proto
  DEPS terrain_sim_proto terrain_dataset_proto terrain_transport_proto terrain_config_proto)

add_library(terrain_ingest_node
  node/src/conversions.cpp
  node/src/frame_source.cpp
  node/src/ingest_node.cpp)
target_include_directories(terrain_ingest_node PUBLIC node/include)
target_link_libraries(terrain_ingest_node
  PUBLIC terrain_ingest_service_proto terrain_sim terrain_dataset terrain_transport terrain_service
  PRIVATE terrain_msg_conversions terrain_core)
terrain_set_warnings(terrain_ingest_node)

add_executable(terrain-ingest main.cpp)
target_link_libraries(terrain-ingest PRIVATE terrain_ingest_node terrain_service terrain_core)
terrain_set_warnings(terrain-ingest)
