add_subdirectory(support)
# The independent plan checker (library, terrain-plan-check, its test): the planner's tests,
# benchmarks and scripts check every plan with it.
add_subdirectory(plan_check)
add_subdirectory(unit)
add_subdirectory(node)
add_subdirectory(integration)
# Another DDS vendor (Cyclone DDS) on our topics; only when Cyclone DDS is installed.
add_subdirectory(interop)
add_subdirectory(octomap_files)
add_subdirectory(system)
add_subdirectory(format)
if(TERRAIN_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
