# terrain_grid_server: the pure library of the grid stage (no DDS): the per-region column store
# (3-D octree regions merged per (x, y) footprint, map_version policy), GridCore (store + grid,
# query answers, snapshots: what terrain-grid runs), snapshots, pictures and plan JSON overlays. Used by terrain-grid and by `terrain grid` / `terrain render`.
find_package(nlohmann_json 3 REQUIRED)

terrain_add_proto_library(terrain_grid_snapshot_proto
  PROTOS grid_snapshot.proto)

add_library(terrain_grid_server
  src/column_store.cpp
  src/grid_core.cpp
  src/grid_files.cpp
  src/grid_query.cpp)
target_include_directories(terrain_grid_server PUBLIC include)
target_link_libraries(terrain_grid_server
  PUBLIC terrain_elevation_grid terrain_elevation_grid_io terrain_raster terrain_render
    terrain_map_types terrain_grid_service_proto
  PRIVATE terrain_grid_snapshot_proto terrain_robot terrain_robot_proto terrain_config terrain_core nlohmann_json::nlohmann_json opencv_core)
terrain_set_warnings(terrain_grid_server)
