# terrain-discovery-server: Fast DDS Discovery Server with the terrain TypeObjects registered.
add_executable(terrain-discovery-server main.cpp)
target_link_libraries(terrain-discovery-server PRIVATE terrain_transport terrain_core fastrtps)
terrain_set_warnings(terrain-discovery-server)
