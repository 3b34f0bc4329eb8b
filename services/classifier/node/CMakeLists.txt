# terrain_classifier_node: the DDS side of the classifier (topics <-> library calls), wire
# conversions and the replicas' shard arithmetic.
add_library(terrain_classifier_node
  src/conversions.cpp
  src/sharding.cpp
  src/classifier_node.cpp)
target_include_directories(terrain_classifier_node PUBLIC include)
target_link_libraries(terrain_classifier_node
  PUBLIC terrain_classifier terrain_classifier_service_proto terrain_msg_conversions terrain_transport terrain_service
    opencv_core
  PRIVATE terrain_core)
terrain_set_warnings(terrain_classifier_node)
