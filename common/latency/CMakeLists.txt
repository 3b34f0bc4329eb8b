# terrain_latency: the pipeline's latency trace (frame -> labelled tile, per stage), no middleware.
add_library(terrain_latency src/pipeline_latency.cpp)
target_include_directories(terrain_latency PUBLIC include)
terrain_set_warnings(terrain_latency)

# terrain_latency_probe: feeds the trace from the stamped topics on a Bus (DDS or in-process).
add_library(terrain_latency_probe src/latency_probe.cpp)
target_include_directories(terrain_latency_probe PUBLIC include)
target_link_libraries(terrain_latency_probe PUBLIC terrain_latency terrain_transport terrain_idl)
terrain_set_warnings(terrain_latency_probe)

if(TERRAIN_BUILD_TESTS)
  terrain_add_gtest(latency_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/latency_test.cpp
    DEPS terrain_latency_probe terrain_latency terrain_transport
    TIMEOUT 60)
endif()
