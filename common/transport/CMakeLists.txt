terrain_add_proto_library(terrain_transport_proto
  PROTOS transport_options.proto
  DEPS terrain_config_proto)

# terrain_transport: typed publishers/subscribers on a Bus: the Fast DDS DCPS API (Participant)
# or in-process delivery for node tests (InProcessBus); QoS by profile.
add_library(terrain_transport
  src/in_process_bus.cpp
  src/participant.cpp
  src/publisher.cpp
  src/subscriber.cpp
  src/topics.cpp
  src/type_objects.cpp
  src/raw_topic.cpp
  src/security.cpp
  src/shm_ports.cpp)
target_include_directories(terrain_transport PUBLIC include)
target_link_libraries(terrain_transport
  PUBLIC terrain_idl terrain_transport_proto fastrtps
  PRIVATE terrain_core)
terrain_set_warnings(terrain_transport)
