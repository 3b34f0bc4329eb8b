#pragma once
// Camera trajectories in the TUM RGB-D / ORB-SLAM2 `CameraTrajectory.txt` format, from files and
// from a live line stream.
//
// File format: one pose per line,
//     timestamp tx ty tz qx qy qz qw
//   timestamp  [s], a decimal number (parsed digit by digit into int64 [ns], no floating-point
//              rounding; more than 9 fractional digits are rounded to the nearest ns; a value
//              in exponent notation, e.g. 1.3e9, is accepted and rounded to the nearest ns)
//   tx ty tz   [m] the camera's optical centre in the world frame W
//   qx qy qz qw  unit quaternion (Hamilton, w last) of the camera's orientation in W
//   i.e. the pose is camera_to_world: p_W = R(q) * p_camera_optical + t.
// Fields are separated by spaces, tabs or commas. Lines whose first non-blank character is '#'
// and blank lines are ignored. Timestamps must be strictly increasing.
//
// Live line protocol (standard input or one UDP datagram per line), for a running SLAM
// process or wrapper:
//     timestamp tx ty tz qx qy qz qw     a pose sample, as in the file format; SLAM is tracking
//     LOST timestamp                     tracking lost at `timestamp` [s]: frames with stamps
//                                        from there up to the next pose sample are LOST
//     # anything / blank line            ignored
//   Keywords are case-insensitive ("lost", "LOST"). Event stamps must increase: a pose after
//   the latest pose and the latest LOST; a LOST after the latest pose (a repeated LOST with an
//   equal or later stamp is accepted and changes nothing). Before the first pose, frames are
//   NOT_INITIALIZED. A bad line (malformed, non-finite, non-unit quaternion, out of order) is
//   skipped and counted, with the reason available to the caller; the stream goes on.
#include <cstdint>
#include <istream>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "services/pose_bridge/lib/pose_bridge_options.pb.h"

namespace terrain {
namespace pose_bridge {

// Bad trajectory input; the message names the source and the line: "file.txt:12: ...".
class TrajectoryError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// One trajectory sample: the camera (optical frame) pose in the world frame at `stamp_ns`.
struct PoseSample {
  int64_t stamp_ns = 0;              // [ns]
  Eigen::Vector3d position{0, 0, 0};  // [m] camera origin in W
  Eigen::Quaterniond orientation{1, 0, 0, 0};  // unit; camera -> W

  Eigen::Isometry3d CameraToWorld() const;
};

using Trajectory = std::vector<PoseSample>;  // strictly increasing stamps

// Parses a decimal timestamp [s] into [ns] without floating-point loss ("1305031102.175304" ->
// 1305031102175304000). Returns false with the reason in `why` on a malformed, negative,
// non-finite or out-of-range value.
bool ParseTimestampNs(const std::string& token, int64_t* stamp_ns, std::string* why);

// "1305031102.175304000" (seconds with 9 decimals) for messages and files.
std::string FormatStamp(int64_t stamp_ns);

// Result of parsing one line.
enum class LineKind {
  kIgnored,  // blank or comment
  kPose,     // a pose sample
  kLost,     // `LOST <timestamp>`
  kError,    // malformed; `error` says why
};

struct ParsedLine {
  LineKind kind = LineKind::kIgnored;
  PoseSample pose;        // kPose
  int64_t stamp_ns = 0;   // kPose and kLost [ns]
  std::string error;      // kError
};

// Parses one line of either format (the file parser rejects kLost lines). Never throws.
ParsedLine ParseLine(const std::string& line, const TrajectoryParseOptions& options);

// Reads a whole trajectory; throws TrajectoryError "<source>:<line>: <reason>" for a malformed
// line, NaN / infinite value, non-unit quaternion (beyond the tolerance), a timestamp going
// backwards or repeated, and "<source>: ..." for an unreadable or empty file (no poses).
Trajectory ParseTrajectory(std::istream& in, const std::string& source_name,
                           const TrajectoryParseOptions& options = TrajectoryParseOptions());
Trajectory ReadTrajectoryFile(const std::string& path,
                              const TrajectoryParseOptions& options = TrajectoryParseOptions());

// Writes the TUM format (stamps with 9 decimals, values with 17 significant digits).
void WriteTrajectory(std::ostream& out, const Trajectory& trajectory);

// Live line stream (protocol above): parses line by line, skipping and counting bad lines.
class LineStreamParser {
 public:
  struct Event {
    LineKind kind = LineKind::kIgnored;  // kPose, kLost, kIgnored, or kError (line skipped)
    PoseSample pose;                     // kPose
    int64_t stamp_ns = 0;                // kPose, kLost [ns]
    std::string error;                   // kError: "<source>:<line>: <reason>"
  };

  explicit LineStreamParser(std::string source_name,
                            const TrajectoryParseOptions& options = TrajectoryParseOptions());

  Event Feed(const std::string& line);

  uint64_t lines() const { return lines_; }
  uint64_t poses() const { return poses_; }
  uint64_t losses() const { return losses_; }
  uint64_t rejected() const { return rejected_; }
  const std::string& last_error() const { return last_error_; }

 private:
  std::string source_;
  TrajectoryParseOptions options_;
  uint64_t lines_ = 0;
  uint64_t poses_ = 0;
  uint64_t losses_ = 0;
  uint64_t rejected_ = 0;
  bool have_pose_ = false;
  bool have_lost_ = false;
  int64_t last_pose_ns_ = 0;
  int64_t last_lost_ns_ = 0;
  std::string last_error_;
};

}  // namespace pose_bridge
}  // namespace terrain
