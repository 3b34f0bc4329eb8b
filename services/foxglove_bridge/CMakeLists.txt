# terrain-foxglove-bridge: the Foxglove WebSocket protocol server for the live operator view
# (services/foxglove_bridge/README.md). lib/ is the bridge without DDS (protocol sessions and
# channels on websocketpp, conversions to Foxglove's schemas), node/ the DDS side, main.cpp the
# executable.
find_path(TERRAIN_WEBSOCKETPP_INCLUDE websocketpp/server.hpp)
if(NOT TERRAIN_WEBSOCKETPP_INCLUDE)
  message(FATAL_ERROR "websocketpp not found (Debian package libwebsocketpp-dev; deploy/install-deps.sh)")
endif()
find_package(Boost 1.74 REQUIRED COMPONENTS system)

# Foxglove's schemas (vendored .proto files of @foxglove/schemas, schemas/SOURCE.txt), compiled
# by protoc into build/generated/foxglove/. Their imports are relative to schemas/ and to
# protobuf's own include directory (google/protobuf/timestamp.proto).
set(TERRAIN_FOXGLOVE_SCHEMAS
  ArrowPrimitive Color CubePrimitive CylinderPrimitive FrameTransform Grid KeyValuePair
  LinePrimitive Log ModelPrimitive PackedElementField Point3 Pose PoseInFrame Quaternion RawImage
  SceneEntity SceneEntityDeletion SceneUpdate SpherePrimitive TextPrimitive TriangleListPrimitive
  Vector2 Vector3)
set(foxglove_protos)
set(foxglove_sources)
set(foxglove_outputs)
foreach(name ${TERRAIN_FOXGLOVE_SCHEMAS})
  list(APPEND foxglove_protos ${CMAKE_CURRENT_SOURCE_DIR}/schemas/foxglove/${name}.proto)
  list(APPEND foxglove_sources ${TERRAIN_GENERATED_DIR}/foxglove/${name}.pb.cc)
  list(APPEND foxglove_outputs ${TERRAIN_GENERATED_DIR}/foxglove/${name}.pb.cc ${TERRAIN_GENERATED_DIR}/foxglove/${name}.pb.h)
endforeach()
add_custom_command(
  OUTPUT ${foxglove_outputs}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${TERRAIN_GENERATED_DIR}
  COMMAND ${TERRAIN_PROTOC} --cpp_out=${TERRAIN_GENERATED_DIR} -I ${CMAKE_CURRENT_SOURCE_DIR}/schemas
          -I ${Protobuf_INCLUDE_DIRS} ${foxglove_protos}
  DEPENDS ${foxglove_protos}
  COMMENT "protoc foxglove schemas"
  VERBATIM)
add_library(terrain_foxglove_schemas_proto ${foxglove_sources})
target_include_directories(terrain_foxglove_schemas_proto SYSTEM PUBLIC ${TERRAIN_GENERATED_DIR})
target_link_libraries(terrain_foxglove_schemas_proto PUBLIC protobuf::libprotobuf)
target_compile_options(terrain_foxglove_schemas_proto PRIVATE -w)

terrain_add_proto_library(terrain_foxglove_bridge_proto
  PROTOS foxglove_bridge_options.proto
  DEPS terrain_config_proto terrain_transport_proto)

# The bridge library: no DDS.
add_library(terrain_foxglove_bridge
  lib/src/ws_server.cpp
  lib/src/schemas.cpp
  lib/src/conversions.cpp
  lib/src/bridge.cpp)
target_include_directories(terrain_foxglove_bridge PUBLIC lib/include)
target_include_directories(terrain_foxglove_bridge SYSTEM PRIVATE ${TERRAIN_WEBSOCKETPP_INCLUDE})
target_link_libraries(terrain_foxglove_bridge
  PUBLIC terrain_foxglove_schemas_proto terrain_elevation_grid Eigen3::Eigen
  PRIVATE terrain_classes terrain_core nlohmann_json::nlohmann_json Boost::system opencv_core opencv_imgproc
          Threads::Threads)
terrain_set_warnings(terrain_foxglove_bridge)

# Wire types -> the library's views (plan, pose, heartbeat): shared by the DDS node and
# terrain-recorder's Foxglove channels (record --foxglove, convert). No participant.
add_library(terrain_foxglove_wire wire/src/wire_views.cpp)
target_include_directories(terrain_foxglove_wire PUBLIC wire/include)
target_link_libraries(terrain_foxglove_wire
  PUBLIC terrain_foxglove_bridge terrain_idl Eigen3::Eigen
  PRIVATE terrain_service)
terrain_set_warnings(terrain_foxglove_wire)

# The DDS node.
add_library(terrain_foxglove_bridge_node node/src/bridge_node.cpp)
target_include_directories(terrain_foxglove_bridge_node PUBLIC node/include)
target_link_libraries(terrain_foxglove_bridge_node
  PUBLIC terrain_foxglove_bridge terrain_foxglove_bridge_proto terrain_transport terrain_service terrain_idl
  PRIVATE terrain_foxglove_wire terrain_grid_client terrain_recorder terrain_mcap terrain_core)
terrain_set_warnings(terrain_foxglove_bridge_node)

add_executable(terrain-foxglove-bridge main.cpp)
target_link_libraries(terrain-foxglove-bridge PRIVATE
  terrain_foxglove_bridge_node terrain_service terrain_config terrain_core)
terrain_set_warnings(terrain-foxglove-bridge)

if(TERRAIN_BUILD_TESTS)
  # The real server in-process on an ephemeral port, real websocketpp clients (no DDS). In the
  # asan label: it feeds the server malformed frames, unknown ops and 100 clients at once
  # (17 s under the CI's ASan + UBSan, 13 tests).
  terrain_add_gtest(foxglove_bridge_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/foxglove_bridge_test.cpp
    DEPS terrain_foxglove_bridge terrain_test_foxglove_client
    TIMEOUT 300 LABELS asan)

  # terrain-foxglove-bridge as a separate process over real DDS (DOMAIN 130): tiles and plans
  # published on DDS arrive as Foxglove messages; a goal comes back as a PlanRequest.
  terrain_add_gtest(foxglove_bridge_node_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/integration/foxglove_bridge_node_test.cpp
    DEPS terrain_foxglove_bridge terrain_test_foxglove_client terrain_transport terrain_service terrain_test_support
    DOMAIN 130 TIMEOUT 120 LABELS dds)
  add_dependencies(foxglove_bridge_node_test terrain-foxglove-bridge)
endif()
