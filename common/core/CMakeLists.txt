# terrain_core: logging, command line, shutdown handling, checked and atomic file writes. No
# third-party dependencies.
execute_process(
  COMMAND git rev-parse --short HEAD
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
  OUTPUT_VARIABLE TERRAIN_GIT_REVISION
  OUTPUT_STRIP_TRAILING_WHITESPACE
  ERROR_QUIET)
if(NOT TERRAIN_GIT_REVISION)
  set(TERRAIN_GIT_REVISION "unknown")
endif()
configure_file(src/terrain_version.h.in ${TERRAIN_GENERATED_DIR}/terrain_version.h @ONLY)

add_library(terrain_core
  src/logging.cpp
  src/command_line.cpp
  src/resources.cpp
  src/subcommands.cpp
  src/shutdown.cpp
  src/atomic_file.cpp)
target_include_directories(terrain_core
  PUBLIC include
  PRIVATE ${TERRAIN_GENERATED_DIR})
target_link_libraries(terrain_core PUBLIC Threads::Threads)
terrain_set_warnings(terrain_core)
