# terrain_service: what every service node shares — start-up (options, domain), status and
# heartbeat publication.
add_library(terrain_service
  src/service_status.cpp
  src/heartbeat.cpp
  src/service_main.cpp
  src/replica_watch.cpp)
target_include_directories(terrain_service PUBLIC include)
target_link_libraries(terrain_service
  PUBLIC terrain_transport terrain_idl terrain_config terrain_core terrain_config_proto)
terrain_set_warnings(terrain_service)
