# The map files opened by OctoMap alone: terrain-octomap-only-reader links only OctoMap.
find_package(octomap REQUIRED)
add_executable(terrain-octomap-only-reader octomap_only_reader.cpp)
target_include_directories(terrain-octomap-only-reader SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_link_libraries(terrain-octomap-only-reader PRIVATE ${OCTOMAP_LIBRARIES})
set_target_properties(terrain-octomap-only-reader PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
terrain_set_warnings(terrain-octomap-only-reader)

terrain_add_gtest(octomap_files_test SOURCES octomap_files_test.cpp
  DEPS terrain_octree terrain_test_support terrain_test_files nlohmann_json::nlohmann_json TIMEOUT 120)
add_dependencies(octomap_files_test terrain terrain-octomap-only-reader)
