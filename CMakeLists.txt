cmake_minimum_required(VERSION 3.22)
project(terrain_semantics
  VERSION 0.1.0
  DESCRIPTION "Semantic terrain mapping and terrain-aware motion planning for a hexapod, as DDS microservices"
  LANGUAGES C CXX)

# Release is the default: most "it is slow" reports in this field are Debug builds.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(TERRAIN_BUILD_TESTS "Build the unit and integration tests" ON)
option(TERRAIN_BUILD_BENCHMARKS "Build the benchmark executables" ON)
# libFuzzer targets (tests/fuzz): clang only; instruments EVERY target of this build with
# libFuzzer coverage + ASan + UBSan, so use a build directory of its own (tests/fuzz/run-fuzz.sh).
option(TERRAIN_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; instruments the whole build)" OFF)

if(TERRAIN_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang" OR NOT CMAKE_C_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "TERRAIN_FUZZ=ON needs clang: -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ "
                        "(libFuzzer and the sanitizer runtimes: Debian package libclang-rt-14-dev)")
  endif()
  # Coverage for libFuzzer on every library; the fuzzer executables link -fsanitize=fuzzer.
  # Undefined behaviour aborts (no recovery) so that the fuzzer records it as a crash.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
                      -fno-omit-frame-pointer -g1)
  add_link_options(-fsanitize=address,undefined)
endif()

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(TerrainHelpers)

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(Protobuf REQUIRED)
find_package(fastcdr REQUIRED)
find_package(fastrtps 2.9 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs ml)
find_package(nlohmann_json 3 REQUIRED)

if(TERRAIN_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
endif()
if(TERRAIN_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# Where the test data live, for tests (the executables find their resources through
# terrain/core/resources.h, never through the source tree).
set(TERRAIN_SOURCE_DIR ${CMAKE_SOURCE_DIR})

# The executables' resources (terrain/core/resources.h): <prefix>/share/terrain/<dir>. The build
# tree has the same layout, build/share/terrain/<dir> linking to deploy/<dir>, so build/bin and
# build/tests find them as an installed tree does.
set(TERRAIN_RESOURCE_DIRS config robots dds launch security systemd)
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/share/terrain)
foreach(dir ${TERRAIN_RESOURCE_DIRS})
  file(CREATE_LINK ${CMAKE_SOURCE_DIR}/deploy/${dir} ${CMAKE_BINARY_DIR}/share/terrain/${dir} SYMBOLIC)
endforeach()
# The foxglove bridge's operator page (plain HTML/JS, services/foxglove_bridge/www).
file(CREATE_LINK ${CMAKE_SOURCE_DIR}/services/foxglove_bridge/www
     ${CMAKE_BINARY_DIR}/share/terrain/foxglove_www SYMBOLIC)
include(GNUInstallDirs)

add_subdirectory(idl)
add_subdirectory(common)
add_subdirectory(services)

# cmake --install build --prefix P: the executables in P/bin (terrain-launch with them), the
# resources in P/share/terrain (README "Install"; the systemd unit and launch files use them).
install(TARGETS terrain terrain-ingest terrain-pose-bridge terrain-octree terrain-classifier
                terrain-grid terrain-planner terrain-recorder terrain-discovery-server
                terrain-foxglove-bridge
        RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(PROGRAMS deploy/terrain-launch DESTINATION ${CMAKE_INSTALL_BINDIR})
# The main job from the installed tree (deploy/run-demo.sh detects P/share/terrain next to it).
install(PROGRAMS deploy/run-demo.sh DESTINATION ${CMAKE_INSTALL_BINDIR} RENAME terrain-demo)
foreach(dir ${TERRAIN_RESOURCE_DIRS})
  install(DIRECTORY deploy/${dir} DESTINATION ${CMAKE_INSTALL_DATADIR}/terrain USE_SOURCE_PERMISSIONS)
endforeach()
install(DIRECTORY services/foxglove_bridge/www/ DESTINATION ${CMAKE_INSTALL_DATADIR}/terrain/foxglove_www)
if(TERRAIN_BUILD_TESTS OR TERRAIN_BUILD_BENCHMARKS)
  add_subdirectory(tests)
endif()
if(TERRAIN_FUZZ)
  if(NOT (TERRAIN_BUILD_TESTS OR TERRAIN_BUILD_BENCHMARKS))
    add_subdirectory(tests/support)  # seeded wire samples for the seed generator
  endif()
  add_subdirectory(tests/fuzz)
endif()
