#pragma once
// Our map / plan / pose / image / health types -> Foxglove's well-known schemas (protobuf), and
// operator goals (foxglove.PoseInFrame, protobuf or JSON) -> a planar goal. No DDS: the node
// converts the wire types into the plain types below.
#include <array>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "foxglove/FrameTransform.pb.h"
#include "foxglove/Grid.pb.h"
#include "foxglove/Log.pb.h"
#include "foxglove/RawImage.pb.h"
#include "foxglove/SceneUpdate.pb.h"
#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/elevation_grid/types.h"

namespace terrain {
namespace foxglove_bridge {

// Cell layout of the foxglove.Grid of a tile (cell_stride 9 bytes, little-endian):
//   elevation float32 @0 [m] (NaN = unknown), class uint8 @4 (255 = unknown),
//   red, green, blue, alpha uint8 @5..8 (the class colour of terrain render; alpha 0 = unknown)
// so the 3D panel can colour by class ("RGBA (separate fields)") and lift by elevation.
inline constexpr uint32_t kGridCellStride = 9;

// One tile of the fine grid as a foxglove.Grid in frame `frame_id` (default "map"). Throws
// std::invalid_argument when the tile's sizes and arrays disagree or its catalogue is unknown.
foxglove::Grid ToGrid(const grid::TileRaster& tile, int64_t stamp_ns,
                      const std::string& frame_id = "map");

// Cell layout of the whole-map coarse foxglove.Grid (/grid_coarse; cell_stride
// kCoarseCellFixedBytes + class count, little-endian):
//   elevation float32 @0 [m] (max of the known fine heights, NaN = unknown), class uint8 @4
//   (majority label, 255 = unknown), red, green, blue, alpha uint8 @5..8 (class colour; alpha 0 =
//   unknown), known uint8 @9 (known fine cells / all, x 255 [1/255]), then one uint8 per class c
//   of the catalogue named "p_<class name>" @10 + c: the class probability of eq. 4 (labelled fine
//   cells with label c / labelled fine cells) x 255, rounded [1/255].
inline constexpr uint32_t kCoarseCellFixedBytes = 10;

// A coarse RegionRaster (ElevationGrid::View::ExtractCoarse) as one foxglove.Grid in `frame_id`.
// Throws std::invalid_argument when the raster is not coarse, its arrays disagree with its size
// or its class count with the catalogue (`catalogue`: "outdoor", "indoor").
foxglove::Grid ToCoarseGrid(const grid::RegionRaster& coarse, const std::string& catalogue,
                            int64_t stamp_ns, const std::string& frame_id = "map");

// The fine grid copied from tiles, for the whole-map coarse foxglove.Grid: the bridge's
// /grid_coarse and the recorder's. About 5 bytes per fine cell. Not thread-safe.
class CoarseMap {
 public:
  // coarse_factor: fine cells per coarse cell side (capped at the tile size). Throws
  // std::invalid_argument when it is below 1.
  explicit CoarseMap(int coarse_factor);
  // Applies a tile; the first sets resolution, tile size and catalogue. True when the map
  // changed (false for a stale or duplicate version). Throws std::invalid_argument for a tile
  // that does not fit (resolution, size, catalogue).
  bool Apply(const grid::TileRaster& tile);
  // The coarse cells holding known fine cells as one foxglove.Grid (ToCoarseGrid); nullopt while
  // no cell is known.
  std::optional<foxglove::Grid> Build(int64_t stamp_ns, const std::string& frame_id = "map") const;

 private:
  int coarse_factor_;
  std::unique_ptr<grid::ElevationGrid> grid_;
};

// What the bridge shows of a PlanResult.
struct PlanView {
  struct State {
    std::array<double, 6> body{};         // x, y, z [m], roll, pitch, yaw [rad]
    std::array<Eigen::Vector3d, 6> feet;  // map frame [m], legs in DESIGN.md order
    std::array<bool, 6> support{};        // leg in support
  };
  std::string request_id;
  std::string status;  // "ok", "no_path", ... (lower case)
  std::string message;
  uint32_t revision = 0;
  double length_m = 0;                       // [m]
  std::vector<Eigen::Vector2d> coarse_path;  // [m]
  std::vector<State> states;
};

struct PlanStyle {
  double body_length = 0.299;    // cube size [m] (Messor II body)
  double body_width = 0.205;     // [m]
  double body_height = 0.05;     // [m]
  double foot_diameter = 0.04;   // sphere size [m]
  double path_thickness = 0.03;  // [m]
};

// A plan as one scene entity "plan/<request_id>" in frame "map": the coarse path as a line
// strip, every body pose as a translucent cube with a heading arrow, footholds as spheres
// (green: leg in support, orange: swinging), a text with status and length at the end.
foxglove::SceneUpdate ToSceneUpdate(const PlanView& plan, int64_t stamp_ns,
                                    const PlanStyle& style = PlanStyle());

// `child_to_parent` (p_parent = T * p_child) as a transform parent -> child.
foxglove::FrameTransform ToFrameTransform(const Eigen::Isometry3d& child_to_parent,
                                          int64_t stamp_ns, const std::string& parent_frame,
                                          const std::string& child_frame);

// An RGB8 image (row-major, 3 * width * height bytes) scaled by `scale` (0, 1] with OpenCV's
// INTER_AREA, as foxglove.RawImage "rgb8". Throws std::invalid_argument on a size mismatch or a
// bad scale.
foxglove::RawImage ToRawImage(uint32_t width, uint32_t height, const std::vector<uint8_t>& rgb,
                              double scale, int64_t stamp_ns,
                              const std::string& frame_id = "camera");

// What the bridge reads of a heartbeat.
struct HeartbeatView {
  uint64_t instance_id = 0;
  std::string service;
  std::string host;
  uint32_t pid = 0;
  std::string state;  // "starting", "running", "degraded", "stopping", "failed"
  std::string last_error;
};

// Heartbeats -> log lines: one when an instance is first seen, when its state changes and when
// its last_error changes (not one per heartbeat). Levels: failed / a new error ERROR, degraded
// WARNING, the rest INFO.
class HeartbeatLog {
 public:
  std::vector<foxglove::Log> Update(const HeartbeatView& heartbeat, int64_t stamp_ns);

 private:
  struct Seen {
    std::string state;
    std::string last_error;
  };
  std::map<uint64_t, Seen> seen_;
};

// A goal from the operator: planar pose in the map frame.
struct GoalPose {
  double x = 0, y = 0;  // [m]
  double yaw = 0;       // [rad], from the orientation (0 for an all-zero quaternion)
  std::string frame_id;
};

// Decodes a goal published on a client channel: encoding "protobuf" with schema
// foxglove.PoseInFrame, or "json" with {"frame_id", "pose": {"position": {x, y, z},
// "orientation": {x, y, z, w}}} (foxglove.PoseInFrame; "header": {"frame_id"} is also read).
// Throws std::invalid_argument naming what is wrong: another schema or encoding, an
// undecodable payload, a missing field, a non-finite value, a frame other than "map" / "".
GoalPose ParseGoal(const std::string& encoding, const std::string& schema_name,
                   const std::string& payload);

}  // namespace foxglove_bridge
}  // namespace terrain
