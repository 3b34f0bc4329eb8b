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

# Where the dependency-free test data and the deploy files live, for tests and tools.
set(TERRAIN_SOURCE_DIR ${CMAKE_SOURCE_DIR})

add_subdirectory(idl)
add_subdirectory(common)
add_subdirectory(services)
if(TERRAIN_BUILD_TESTS OR TERRAIN_BUILD_BENCHMARKS)
  add_subdirectory(tests)
endif()
if(TERRAIN_FUZZ)
  if(NOT (TERRAIN_BUILD_TESTS OR TERRAIN_BUILD_BENCHMARKS))
    add_subdirectory(tests/support)  # seeded wire samples for the seed generator
  endif()
  add_subdirectory(tests/fuzz)
endif()
