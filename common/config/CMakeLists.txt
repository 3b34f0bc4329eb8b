# terrain_config_proto: the field annotations (unit, range) and the shared option messages.
terrain_add_proto_library(terrain_config_proto
  PROTOS field_options.proto logging_options.proto)

# terrain_config: load protobuf text option files and validate them once at start-up.
add_library(terrain_config src/options_file.cpp)
target_include_directories(terrain_config PUBLIC include)
target_link_libraries(terrain_config PUBLIC terrain_config_proto protobuf::libprotobuf)
terrain_set_warnings(terrain_config)
