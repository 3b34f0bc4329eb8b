# terrain_mcap: MCAP writer, CRC-checking reader and recovery (https://mcap.dev/spec), plus the
# OMG IDL text of the wire types as self-contained schemas. No DDS headers.
find_package(ZLIB REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TERRAIN_ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(TERRAIN_LZ4 REQUIRED IMPORTED_TARGET liblz4)

# The IDL files, embedded at build time into a generated source of the build tree.
set(TERRAIN_MCAP_IDLS
  ${CMAKE_SOURCE_DIR}/idl/terrain_common.idl
  ${CMAKE_SOURCE_DIR}/idl/terrain_sensor.idl
  ${CMAKE_SOURCE_DIR}/idl/terrain_slam.idl
  ${CMAKE_SOURCE_DIR}/idl/terrain_blocks.idl
  ${CMAKE_SOURCE_DIR}/idl/terrain_grid.idl
  ${CMAKE_SOURCE_DIR}/idl/terrain_plan.idl
  ${CMAKE_SOURCE_DIR}/idl/terrain_system.idl)
set(TERRAIN_MCAP_EMBEDDED ${TERRAIN_GENERATED_DIR}/terrain_mcap/embedded_idl.cpp)
string(REPLACE ";" "|" terrain_mcap_idl_arg "${TERRAIN_MCAP_IDLS}")  # ; would split the argument
add_custom_command(
  OUTPUT ${TERRAIN_MCAP_EMBEDDED}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${TERRAIN_GENERATED_DIR}/terrain_mcap
  COMMAND ${CMAKE_COMMAND} -DOUTPUT=${TERRAIN_MCAP_EMBEDDED} "-DIDLS=${terrain_mcap_idl_arg}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_idl.cmake
  DEPENDS ${TERRAIN_MCAP_IDLS} ${CMAKE_CURRENT_SOURCE_DIR}/cmake/embed_idl.cmake
  COMMENT "embedding idl/*.idl as MCAP schemas"
  VERBATIM)

add_library(terrain_mcap
  src/format.cpp
  src/scanner.cpp
  src/writer.cpp
  src/reader.cpp
  src/recover.cpp
  src/idl_schema.cpp
  ${TERRAIN_MCAP_EMBEDDED})
target_include_directories(terrain_mcap PUBLIC include PRIVATE src)
target_link_libraries(terrain_mcap PRIVATE terrain_core ZLIB::ZLIB PkgConfig::TERRAIN_ZSTD PkgConfig::TERRAIN_LZ4)
terrain_set_warnings(terrain_mcap)

if(TERRAIN_BUILD_TESTS)
  terrain_add_gtest(mcap_test SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/mcap_test.cpp
    DEPS terrain_mcap LABELS asan)
endif()
