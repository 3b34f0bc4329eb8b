# terrain_service: what every service node shares — status and heartbeat publication.
add_library(terrain_service
  src/service_status.cpp
  src/heartbeat.cpp)
target_include_directories(terrain_service PUBLIC include)
target_link_libraries(terrain_service PUBLIC terrain_transport terrain_idl PRIVATE terrain_core)
terrain_set_warnings(terrain_service)
