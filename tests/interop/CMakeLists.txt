# Interoperability with another DDS vendor: Eclipse Cyclone DDS 0.10 (Debian: cyclonedds-dev,
# cyclonedds-tools). terrain-cyclone-peer is a Cyclone C program whose types Cyclone's idlc
# generates at build time, into this build directory, from idl/*.idl unchanged;
# cyclone_interop_test runs it against our transport, terrain-grid and terrain-planner
# (DOMAIN 131).
# Optional: without Cyclone DDS the project builds and tests as before.
find_package(CycloneDDS CONFIG QUIET)
if(NOT CycloneDDS_FOUND)
  message(STATUS "Cyclone DDS not found: the DDS interop test (tests/interop) is not built "
                 "(apt-get install cyclonedds-dev cyclonedds-tools to build it)")
  return()
endif()
message(STATUS "Cyclone DDS ${CycloneDDS_VERSION} found: building the DDS interop test (tests/interop)")

# -x final: the extensibility idlc uses today for types without an annotation, and the only
# one Fast DDS 2.9 / fastddsgen 2.3 implements; written out so that a newer idlc (whose default
# may become appendable) still generates the wire types we send.
set(idls terrain_common terrain_sensor terrain_slam terrain_blocks terrain_grid terrain_plan terrain_system)
set(idl_files)
foreach(idl ${idls})
  list(APPEND idl_files ${CMAKE_SOURCE_DIR}/idl/${idl}.idl)
endforeach()
idlc_generate(TARGET terrain_cyclone_idl FILES ${idl_files} INCLUDES ${CMAKE_SOURCE_DIR}/idl
              DEFAULT_EXTENSIBILITY final)

add_executable(terrain-cyclone-peer cyclone_peer.c)
target_link_libraries(terrain-cyclone-peer PRIVATE terrain_cyclone_idl CycloneDDS::ddsc)
# Generated code and Cyclone's headers are not ours to lint; the program itself is kept clean.
target_compile_options(terrain-cyclone-peer PRIVATE -Wall -Wextra)
set_target_properties(terrain-cyclone-peer PROPERTIES C_STANDARD 11
  RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)

terrain_add_gtest(cyclone_interop_test SOURCES cyclone_interop_test.cpp
  DEPS terrain_transport terrain_test_support terrain_grid_server terrain_elevation_grid
       terrain_test_planner_samples
  DOMAIN 131 TIMEOUT 180 LABELS dds)
add_dependencies(cyclone_interop_test terrain-cyclone-peer terrain-grid terrain-planner)
