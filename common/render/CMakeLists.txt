# terrain_render: PNG pictures of class / elevation / scalar maps with legends, colour bars,
# scale bars and path / foothold overlays. OpenCV only.
add_library(terrain_render src/render.cpp)
target_include_directories(terrain_render PUBLIC include)
target_link_libraries(terrain_render
  PUBLIC terrain_classes opencv_core
  PRIVATE opencv_imgproc opencv_imgcodecs)
terrain_set_warnings(terrain_render)

if(TERRAIN_BUILD_TESTS)
  terrain_add_gtest(render_test
    SOURCES ${CMAKE_SOURCE_DIR}/tests/unit/render_test.cpp
    DEPS terrain_render opencv_imgcodecs opencv_imgproc
    TIMEOUT 60 LABELS asan)
endif()
