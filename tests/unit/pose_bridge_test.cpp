// Tests of terrain_pose_bridge: trajectory parsing, association, map frame, Umeyama, ATE / RPE,
// and the `terrain ate` subcommand.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <limits>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <unistd.h>

#include "terrain/testing/files.h"
#include "terrain/pose_bridge/alignment.h"
#include "terrain/pose_bridge/map_frame.h"
#include "terrain/pose_bridge/pose_bridge.h"
#include "terrain/pose_bridge/trajectory.h"
#include "terrain/pose_bridge/trajectory_store.h"
#include "terrain/testing/process.h"

namespace pb = terrain::pose_bridge;

namespace {

constexpr int64_t kSecond = 1000000000;

std::string ParseError(const std::string& text) {
  std::istringstream in(text);
  try {
    pb::ParseTrajectory(in, "traj.txt");
  } catch (const pb::TrajectoryError& e) {
    return e.what();
  }
  return "<no error>";
}

bool AllNan(const Eigen::Isometry3d& t) {
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c)
      if (!std::isnan(t.matrix()(r, c))) return false;
  return true;
}

double RotationError(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

pb::PoseSample Sample(int64_t stamp_ns, const Eigen::Vector3d& p,
                      const Eigen::Quaterniond& q = Eigen::Quaterniond::Identity()) {
  pb::PoseSample s;
  s.stamp_ns = stamp_ns;
  s.position = p;
  s.orientation = q.normalized();
  return s;
}

// Constant linear and angular velocity: exact for lerp + slerp.
struct Motion {
  Eigen::Vector3d p0{0.3, -0.2, 1.1};
  Eigen::Vector3d v{0.4, 0.1, -0.05};  // [m/s]
  Eigen::Quaterniond q0{Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized())};
  Eigen::Vector3d axis{Eigen::Vector3d(-0.3, 1, 0.2).normalized()};
  double w = 0.9;  // [rad/s]
  int64_t origin_ns = 0;  // time origin [ns], keeps t small for double precision

  Eigen::Vector3d Position(double t) const { return p0 + v * t; }
  Eigen::Quaterniond Orientation(double t) const {
    return q0 * Eigen::Quaterniond(Eigen::AngleAxisd(w * t, axis));
  }
  pb::PoseSample At(int64_t stamp_ns) const {
    const double t = static_cast<double>(stamp_ns - origin_ns) * 1e-9;
    return Sample(stamp_ns, Position(t), Orientation(t));
  }
};

}  // namespace

// ---------------------------------------------------------------------------------------------
// Parsing

TEST(Timestamp, ParsesDecimalSecondsExactly) {
  int64_t ns = 0;
  std::string why;
  ASSERT_TRUE(pb::ParseTimestampNs("1305031102.175304", &ns, &why)) << why;
  EXPECT_EQ(ns, 1305031102175304000LL);
  ASSERT_TRUE(pb::ParseTimestampNs("1305031102.123456789", &ns, &why));
  EXPECT_EQ(ns, 1305031102123456789LL);
  ASSERT_TRUE(pb::ParseTimestampNs("12", &ns, &why));
  EXPECT_EQ(ns, 12 * kSecond);
  ASSERT_TRUE(pb::ParseTimestampNs(".5", &ns, &why));
  EXPECT_EQ(ns, kSecond / 2);
  ASSERT_TRUE(pb::ParseTimestampNs("0.0000000015", &ns, &why));  // rounds to the nearest ns
  EXPECT_EQ(ns, 2);
  ASSERT_TRUE(pb::ParseTimestampNs("1.3e9", &ns, &why));
  EXPECT_EQ(ns, 1300000000LL * kSecond);
  EXPECT_FALSE(pb::ParseTimestampNs("-1.0", &ns, &why));
  EXPECT_NE(why.find("negative"), std::string::npos);
  EXPECT_FALSE(pb::ParseTimestampNs("nan", &ns, &why));
  EXPECT_NE(why.find("finite"), std::string::npos);
  EXPECT_FALSE(pb::ParseTimestampNs("12.3.4", &ns, &why));
  EXPECT_FALSE(pb::ParseTimestampNs("abc", &ns, &why));
  EXPECT_EQ(pb::FormatStamp(1305031102175304000LL), "1305031102.175304000");
}

TEST(TrajectoryFile, ParsesCommentsBlankLinesAndRenormalises) {
  std::istringstream in(
      "# timestamp tx ty tz qx qy qz qw\n"
      "\n"
      "1305031102.175304 1.0 2.0 3.0 0 0 0 1\n"
      "   \t\n"
      "1305031102.211214,1.5,2.5,3.5,0,0,0.7071,0.7074\r\n");  // |q| = 1.00031: renormalised
  const pb::Trajectory t = pb::ParseTrajectory(in, "traj.txt");
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].stamp_ns, 1305031102175304000LL);
  EXPECT_EQ(t[1].stamp_ns, 1305031102211214000LL);
  EXPECT_EQ(t[0].position, Eigen::Vector3d(1, 2, 3));
  EXPECT_NEAR(t[1].orientation.norm(), 1.0, 1e-15);
  EXPECT_NEAR(t[1].orientation.z(), 0.7071 / std::hypot(0.7071, 0.7074), 1e-15);
}

TEST(TrajectoryFile, EveryBadInputNamesFileAndLine) {
  const std::string ok = "1.0 0 0 0 0 0 0 1\n";
  EXPECT_EQ(ParseError(ok + "# c\n2.0 0 0 0 0 0 1\n"),
            "traj.txt:3: expected 8 fields (timestamp tx ty tz qx qy qz qw), got 7");
  EXPECT_EQ(ParseError(ok + "2.0 0 0 0 0 0 0 1 9\n"),
            "traj.txt:2: expected 8 fields (timestamp tx ty tz qx qy qz qw), got 9");
  EXPECT_EQ(ParseError(ok + "2.0 0 zero 0 0 0 0 1\n"),
            "traj.txt:2: field 'ty' = 'zero' is not a number");
  EXPECT_EQ(ParseError(ok + "2.0 0 0 0 0 0 0 1.01\n"),
            "traj.txt:2: quaternion (qx qy qz qw) has norm 1.01, not within 0.001 of 1");
  EXPECT_EQ(ParseError(ok + "\n2.0 0 0 0 0 0 0 0\n"),
            "traj.txt:3: quaternion (qx qy qz qw) has norm 0, not within 0.001 of 1");
  EXPECT_EQ(ParseError(ok + "2.0 nan 0 0 0 0 0 1\n"), "traj.txt:2: field 'tx' is NaN");
  EXPECT_EQ(ParseError(ok + "2.0 0 0 -inf 0 0 0 1\n"), "traj.txt:2: field 'tz' is infinite");
  EXPECT_EQ(ParseError(ok + "NaN 0 0 0 0 0 0 1\n"),
            "traj.txt:2: timestamp 'NaN' is not a finite number");
  EXPECT_EQ(ParseError(ok + "2.0 0 0 0 0 0 0 1\n1.5 0 0 0 0 0 0 1\n"),
            "traj.txt:3: timestamp 1.500000000 s goes backwards (line 2 has 2.000000000 s)");
  EXPECT_EQ(ParseError(ok + "# c\n1.000 0 0 0 0 0 0 1\n"),
            "traj.txt:3: duplicated timestamp 1.000000000 s (also on line 1)");
  EXPECT_EQ(ParseError(ok + "LOST 2.0\n"),
            "traj.txt:2: 'LOST' lines belong to the live stream, not to a trajectory file");
  EXPECT_EQ(ParseError(""), "traj.txt: no poses (the file is empty or has only comments)");
  EXPECT_EQ(ParseError("# only\n\n# comments\n"),
            "traj.txt: no poses (the file is empty or has only comments)");
  try {
    pb::ReadTrajectoryFile("/nonexistent/dir/traj.txt");
    FAIL() << "no error";
  } catch (const pb::TrajectoryError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/dir/traj.txt: cannot open the trajectory file");
  }
}

TEST(TrajectoryFile, QuaternionToleranceIsConfigurable) {
  pb::TrajectoryParseOptions loose;
  loose.set_quaternion_tolerance(0.02);
  std::istringstream in("1.0 0 0 0 0 0 0 1.01\n");
  const pb::Trajectory t = pb::ParseTrajectory(in, "traj.txt", loose);
  ASSERT_EQ(t.size(), 1u);
  EXPECT_NEAR(t[0].orientation.w(), 1.0, 1e-15);
}

TEST(TrajectoryFile, WriteThenReadRoundTrips) {
  const Motion m;
  pb::Trajectory t;
  for (int i = 0; i < 20; ++i) t.push_back(m.At(1305031102000000000LL + i * 33333333LL));
  std::stringstream io;
  pb::WriteTrajectory(io, t);
  const pb::Trajectory back = pb::ParseTrajectory(io, "roundtrip");
  ASSERT_EQ(back.size(), t.size());
  for (size_t i = 0; i < t.size(); ++i) {
    EXPECT_EQ(back[i].stamp_ns, t[i].stamp_ns);
    EXPECT_LT((back[i].position - t[i].position).norm(), 1e-15);
    EXPECT_LT(back[i].orientation.angularDistance(t[i].orientation), 1e-12);
  }
}

TEST(LineStream, SkipsAndCountsBadLinesWithReasons) {
  pb::LineStreamParser parser("stream:stdin");
  EXPECT_EQ(parser.Feed("# ORB-SLAM2 wrapper").kind, pb::LineKind::kIgnored);
  EXPECT_EQ(parser.Feed("1.0 0 0 0 0 0 0 1").kind, pb::LineKind::kPose);
  auto bad = parser.Feed("1.1 0 0 0 0 0");
  EXPECT_EQ(bad.kind, pb::LineKind::kError);
  EXPECT_EQ(bad.error, "stream:stdin:3: expected 8 fields (timestamp tx ty tz qx qy qz qw), got 6");
  EXPECT_EQ(parser.Feed("1.2 0 0 0 0 0 0 2").kind, pb::LineKind::kError);  // non-unit
  EXPECT_EQ(parser.Feed("0.5 0 0 0 0 0 0 1").error,
            "stream:stdin:5: pose timestamp 0.500000000 s is not after the previous pose's "
            "1.000000000 s");
  const auto lost = parser.Feed("LOST 1.5");
  EXPECT_EQ(lost.kind, pb::LineKind::kLost);
  EXPECT_EQ(lost.stamp_ns, 3 * kSecond / 2);
  EXPECT_EQ(parser.Feed("lost 1.6").kind, pb::LineKind::kLost);  // still lost: accepted
  EXPECT_EQ(parser.Feed("LOST").kind, pb::LineKind::kError);
  EXPECT_EQ(parser.Feed("1.4 0 0 0 0 0 0 1").kind, pb::LineKind::kError);  // before the loss
  EXPECT_EQ(parser.Feed("2.0 0 0 0 0 0 0 1").kind, pb::LineKind::kPose);   // recovered
  EXPECT_EQ(parser.lines(), 10u);
  EXPECT_EQ(parser.poses(), 2u);
  EXPECT_EQ(parser.losses(), 2u);
  EXPECT_EQ(parser.rejected(), 5u);
  EXPECT_EQ(parser.last_error(),
            "stream:stdin:9: pose timestamp 1.400000000 s is not after the LOST report at "
            "1.600000000 s");
}

// ---------------------------------------------------------------------------------------------
// Association

TEST(Association, InterpolationIsExactOnConstantVelocityMotion) {
  const int64_t t0 = 1305031102000000000LL;
  Motion m;
  m.origin_ns = t0;
  pb::AssociationOptions options;
  options.set_max_gap_s(0.05);
  pb::TrajectoryStore store(options);
  for (int i = 0; i <= 100; ++i) store.AddSample(m.At(t0 + i * 33333333LL));  // 30 Hz
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int64_t> stamp(t0, t0 + 100 * 33333333LL);
  double worst_position = 0, worst_angle = 0;
  for (int k = 0; k < 500; ++k) {
    const int64_t t = stamp(rng);
    const pb::WorldPose pose = store.Associate(t);
    ASSERT_EQ(pose.state, pb::TrackingState::kTracking) << t;
    const pb::PoseSample truth = m.At(t);
    worst_position = std::max(worst_position, (pose.camera_to_world.translation() - truth.position).norm());
    worst_angle = std::max(worst_angle,
                           RotationError(pose.camera_to_world.linear(), truth.orientation.toRotationMatrix()));
  }
  EXPECT_LT(worst_position, 1e-12);
  EXPECT_LT(worst_angle, 1e-12);
  // Midpoint by hand: slerp of a rotation about a fixed axis is the half angle.
  const pb::PoseSample a = Sample(0, Eigen::Vector3d(0, 0, 0), Eigen::Quaterniond::Identity());
  const pb::PoseSample b = Sample(10, Eigen::Vector3d(2, 4, -6),
                                  Eigen::Quaterniond(Eigen::AngleAxisd(1.0, Eigen::Vector3d::UnitZ())));
  const Eigen::Isometry3d mid = pb::Interpolate(a, b, 0.25);
  EXPECT_LT((mid.translation() - Eigen::Vector3d(0.5, 1, -1.5)).norm(), 1e-15);
  EXPECT_NEAR(Eigen::AngleAxisd(mid.linear()).angle(), 0.25, 1e-15);
}

TEST(Association, SlerpTakesTheShortWayForSignFlippedQuaternions) {
  pb::TrajectoryStore store;
  const Eigen::Quaterniond qa(Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()));
  Eigen::Quaterniond qb(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX()));
  qb.coeffs() = -qb.coeffs();  // same rotation, opposite hemisphere
  store.AddSample(Sample(0, Eigen::Vector3d::Zero(), qa));
  store.AddSample(Sample(20000000, Eigen::Vector3d::Zero(), qb));
  const pb::WorldPose mid = store.Associate(10000000);
  ASSERT_EQ(mid.state, pb::TrackingState::kTracking);
  EXPECT_NEAR(Eigen::AngleAxisd(mid.camera_to_world.linear()).angle(), 0.3, 1e-12);
}

TEST(Association, OutOfGapUntrackedAndUninitialisedFramesNeverGetAPose) {
  pb::AssociationOptions options;
  options.set_max_gap_s(0.05);
  options.set_match_tolerance_s(1e-4);
  pb::TrajectoryStore store(options);
  const Motion m;
  // Samples at 1.00, 1.04 (gap 0.04: ok), 1.20 (gap 0.16: too far), 1.23, then LOST at 1.25,
  // recovered at 1.40, 1.43.
  for (double s : {1.00, 1.04, 1.20, 1.23}) store.AddSample(m.At(std::llround(s * 1e9)));
  store.MarkLost(std::llround(1.25 * 1e9));
  for (double s : {1.40, 1.43}) store.AddSample(m.At(std::llround(s * 1e9)));

  struct Case {
    double t;
    pb::TrackingState state;
  };
  const Case cases[] = {
      {0.90, pb::TrackingState::kNotInitialized},  // before the first sample
      {0.99995, pb::TrackingState::kTracking},     // within the match tolerance of 1.00
      {1.02, pb::TrackingState::kTracking},        // interpolated
      {1.10, pb::TrackingState::kUnassociated},    // bracketing samples 0.16 s apart
      {1.19, pb::TrackingState::kUnassociated},
      {1.20, pb::TrackingState::kTracking},        // exact sample next to a gap
      {1.22, pb::TrackingState::kTracking},
      {1.24, pb::TrackingState::kUnassociated},    // after 1.23, but a LOST comes before 1.40
      {1.25, pb::TrackingState::kLost},
      {1.30, pb::TrackingState::kLost},
      {1.3998, pb::TrackingState::kLost},
      {1.39995, pb::TrackingState::kTracking},     // within the match tolerance of 1.40
      {1.40, pb::TrackingState::kTracking},        // recovered
      {1.415, pb::TrackingState::kTracking},
      {1.43, pb::TrackingState::kTracking},        // last sample, exact
      {1.4302, pb::TrackingState::kUnassociated},  // after the end: never extrapolated
      {5.0, pb::TrackingState::kUnassociated},
  };
  for (const auto& c : cases) {
    const int64_t t = std::llround(c.t * 1e9);
    const pb::WorldPose pose = store.Associate(t);
    EXPECT_EQ(pose.state, c.state) << "t = " << c.t << " got " << pb::TrackingStateName(pose.state);
    if (pose.state == pb::TrackingState::kTracking) {
      EXPECT_LT((pose.camera_to_world.translation() - m.At(t).position).norm(), 1e-4) << c.t;
    } else {
      EXPECT_TRUE(AllNan(pose.camera_to_world)) << "a non-tracking frame got a pose at " << c.t;
    }
  }
  EXPECT_TRUE(store.Settled(std::llround(1.30 * 1e9)));
  EXPECT_FALSE(store.Settled(std::llround(1.4302 * 1e9)));
  EXPECT_THROW(store.AddSample(m.At(std::llround(1.43 * 1e9))), std::invalid_argument);
  EXPECT_THROW(store.MarkLost(std::llround(1.42 * 1e9)), std::invalid_argument);
}

TEST(Association, EmptyStoreIsNotInitialisedAndLostBeforeInitIsLost) {
  pb::TrajectoryStore store;
  EXPECT_EQ(store.Associate(5).state, pb::TrackingState::kNotInitialized);
  EXPECT_FALSE(store.Settled(5));
  store.MarkLost(10);
  EXPECT_EQ(store.Associate(5).state, pb::TrackingState::kNotInitialized);
  EXPECT_EQ(store.Associate(10).state, pb::TrackingState::kLost);
}

// Frame stamps come from the network and may be anywhere in int64 (fuzz finding: INT64_MIN
// overflowed `sample - t` in Associate and `latest - t` in Settled).
TEST(Association, ExtremeFrameStampsAreAnsweredWithoutOverflow) {
  pb::TrajectoryStore store;
  for (int64_t t : {kSecond, kSecond + 33'000'000}) {
    pb::PoseSample s;
    s.stamp_ns = t;
    store.AddSample(s);
  }
  store.MarkLost(2 * kSecond);
  const int64_t lowest = std::numeric_limits<int64_t>::min();
  const int64_t highest = std::numeric_limits<int64_t>::max();
  EXPECT_EQ(store.Associate(lowest).state, pb::TrackingState::kNotInitialized);
  EXPECT_EQ(store.Associate(highest).state, pb::TrackingState::kLost);
  EXPECT_TRUE(store.Settled(lowest));
  EXPECT_FALSE(store.Settled(highest));
  pb::TrajectoryStore no_loss;
  pb::PoseSample s;
  s.stamp_ns = 0;
  no_loss.AddSample(s);
  EXPECT_EQ(no_loss.Associate(highest).state, pb::TrackingState::kUnassociated);
  EXPECT_EQ(no_loss.Associate(lowest).state, pb::TrackingState::kNotInitialized);
}

TEST(Association, BadOptionsAreRejected) {
  pb::AssociationOptions options;
  options.set_max_gap_s(-1);
  EXPECT_THROW(pb::TrajectoryStore{options}, std::invalid_argument);
}

// A live SLAM stream with a tracking loss drives the bridge; a map consumer integrating only
// TRACKING frames receives exactly the frames that had a fresh pose.
TEST(PoseBridge, UntrackedFramesNeverReachTheMap) {
  pb::PoseBridgeOptions options;
  options.mutable_association()->set_max_gap_s(0.05);
  pb::PoseBridge bridge(options);
  pb::LineStreamParser parser("stream:udp:5005");
  const Motion m;
  std::ostringstream stream;
  // SLAM poses at 30 Hz for frames 0..29, lost during frames 30..44, back from 45 to 59;
  // one garbled line in the middle.
  const int64_t t0 = 100 * kSecond;
  const int64_t period = 33333333;
  std::vector<std::string> lines;
  for (int i = 0; i < 60; ++i) {
    const int64_t t = t0 + i * period;
    if (i == 30) lines.push_back("LOST " + pb::FormatStamp(t));
    if (i >= 30 && i < 45) continue;
    std::ostringstream line;
    pb::WriteTrajectory(line, {m.At(t)});
    std::string text = line.str();
    text.pop_back();
    if (i == 12) text = text.substr(0, text.size() / 2);  // truncated datagram
    lines.push_back(text);
  }
  for (const auto& line : lines) bridge.Apply(parser.Feed(line));
  EXPECT_EQ(parser.rejected(), 1u);

  std::set<int> integrated;
  for (int i = 0; i < 60; ++i) {
    const int64_t frame_stamp = t0 + i * period + 5000000;  // frames 5 ms after the poses
    const pb::AssociatedPose pose = bridge.PoseAt(frame_stamp);
    if (pose.state == pb::TrackingState::kTracking) {
      integrated.insert(i);
      EXPECT_LT((pose.camera_to_map.translation() - m.At(frame_stamp).position).norm(), 1e-9) << i;
    } else {
      EXPECT_TRUE(AllNan(pose.camera_to_map)) << i;
    }
  }
  std::set<int> expected;
  for (int i = 0; i < 59; ++i) {
    // Frame 11: bracket 11..13 (frame 12's pose was garbled) is 0.067 s > max gap. Frame 29
    // precedes the LOST report; 30..44 are lost; frame 59 has no later pose.
    if (i == 11 || i == 12 || (i >= 29 && i < 45)) continue;
    expected.insert(i);
  }
  EXPECT_EQ(integrated, expected);
  EXPECT_EQ(bridge.PoseAt(t0 + 35 * period).state, pb::TrackingState::kLost);
  EXPECT_EQ(bridge.PoseAt(t0 - kSecond).state, pb::TrackingState::kNotInitialized);
}

// ---------------------------------------------------------------------------------------------
// Map frame

TEST(MapFrame, OpticalToBodyConvention) {
  const Eigen::Matrix3d r = pb::OpticalFromBody();
  // body x (forward) = optical z, body y (left) = optical -x, body z (up) = optical -y.
  EXPECT_EQ(r * Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitZ());
  EXPECT_EQ(r * Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitX());
  EXPECT_EQ(r * Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitY());
  EXPECT_NEAR(r.determinant(), 1.0, 1e-15);
  // A level camera looking along map +x: optical z = map x, optical x = map -y, optical y = map -z.
  Eigen::Isometry3d optical_to_map = Eigen::Isometry3d::Identity();
  optical_to_map.linear() = r.transpose();
  optical_to_map.translation() = Eigen::Vector3d(1, 2, 0.3);
  const Eigen::Isometry3d body_to_map = pb::BodyPoseFromOptical(optical_to_map);
  EXPECT_LT((body_to_map.linear() - Eigen::Matrix3d::Identity()).norm(), 1e-15);
  EXPECT_EQ(body_to_map.translation(), Eigen::Vector3d(1, 2, 0.3));
  EXPECT_LT((pb::OpticalPoseFromBody(body_to_map).matrix() - optical_to_map.matrix()).norm(), 1e-15);
}

TEST(MapFrame, Equation1WithMapTransformAndGivenRotation) {
  pb::MapFrameOptions options;
  options.set_gravity_alignment(pb::MapFrameOptions::GIVEN_ROTATION);
  auto* g = options.mutable_gravity_rotation()->mutable_rpy();
  g->set_roll_rad(-M_PI / 2);  // the optical frame of a level camera: G_from_W = body_from_optical
  g->set_yaw_rad(-M_PI / 2);
  auto* m = options.mutable_map_transform();
  m->set_x_m(1.0);
  m->set_y_m(-2.0);
  m->mutable_quaternion()->set_z(std::sin(0.25));
  m->mutable_quaternion()->set_w(std::cos(0.25));  // yaw 0.5 rad
  pb::MapFrame frame(options);
  ASSERT_TRUE(frame.ready());
  EXPECT_LT((frame.gravity_from_world().linear() - pb::OpticalFromBody().transpose()).norm(), 1e-12);

  Eigen::Isometry3d c = Eigen::Isometry3d::Identity();
  c.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  c.translation() = Eigen::Vector3d(0.5, -0.2, 2.0);
  Eigen::Isometry3d m_pose = Eigen::Isometry3d::Identity();
  m_pose.linear() = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  m_pose.translation() = Eigen::Vector3d(1.0, -2.0, 0);
  Eigen::Isometry3d g_from_w = Eigen::Isometry3d::Identity();
  g_from_w.linear() = pb::OpticalFromBody().transpose();
  const Eigen::Isometry3d expected = m_pose.inverse() * g_from_w * c;  // p^M = M^-1 C p^C
  EXPECT_LT((frame.CameraToMap(c).matrix() - expected.matrix()).norm(), 1e-12);
  const Eigen::Vector3d p_c(0.1, 0.2, 1.5);
  EXPECT_LT((frame.CameraToMap(c) * p_c - m_pose.inverse() * (g_from_w * (c * p_c))).norm(), 1e-12);

  pb::MapFrameOptions bad;
  bad.mutable_map_transform()->mutable_quaternion()->set_w(2.0);
  try {
    pb::MapFrame{bad};
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("map_frame.map_transform: quaternion"), std::string::npos)
        << e.what();
  }
  pb::MapFrameOptions missing;
  missing.set_gravity_alignment(pb::MapFrameOptions::GIVEN_ROTATION);
  EXPECT_THROW(pb::MapFrame{missing}, std::invalid_argument);
}

namespace {

// A tilted camera (pitch down, some roll) 0.4 m above a ground plane with two walls (together
// more points than the ground) and clutter; points in the camera's optical frame.
struct TiltedScene {
  double pitch = 0.45, roll = 0.12, height = 0.4;  // [rad], [rad], [m]
  Eigen::Isometry3d optical_to_gravity;            // the true G_from_W for W = this camera
  Eigen::Matrix3Xd points;

  // `wall_base_m`: walls start this high above the ground (0: they touch it).
  TiltedScene(uint64_t seed, double noise_m, double wall_base_m = 0) {
    optical_to_gravity = Eigen::Isometry3d::Identity();
    optical_to_gravity.linear() = pb::RotationFromRpy(roll, pitch, 0) * pb::OpticalFromBody().transpose();
    optical_to_gravity.translation() = Eigen::Vector3d(0, 0, height);
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0, 1);
    std::normal_distribution<double> noise(0, noise_m);
    std::vector<Eigen::Vector3d> g;
    for (int i = 0; i < 1500; ++i) g.emplace_back(0.3 + 2.7 * u(rng), -1.5 + 3 * u(rng), noise(rng));
    for (int i = 0; i < 1800; ++i) g.emplace_back(2.0 + noise(rng), -1.5 + 3 * u(rng), wall_base_m + 2 * u(rng));
    for (int i = 0; i < 1000; ++i) g.emplace_back(0.3 + 1.7 * u(rng), 1.2 + noise(rng), wall_base_m + 2 * u(rng));
    for (int i = 0; i < 300; ++i) g.emplace_back(0.3 + 2 * u(rng), -1.5 + 3 * u(rng), 0.05 + u(rng));
    points.resize(3, static_cast<Eigen::Index>(g.size()));
    const Eigen::Isometry3d to_camera = optical_to_gravity.inverse();
    for (size_t i = 0; i < g.size(); ++i) points.col(static_cast<Eigen::Index>(i)) = to_camera * g[i];
  }
};

}  // namespace

TEST(MapFrame, GroundPlaneAlignmentRecoversAKnownTiltDespiteWalls) {
  const TiltedScene scene(11, 0.002);
  pb::MapFrameOptions options;
  options.set_gravity_alignment(pb::MapFrameOptions::GROUND_PLANE);
  options.mutable_ground_plane()->set_expected_pitch_rad(0.35);  // roughly known mount
  options.mutable_ground_plane()->set_max_tilt_rad(0.6);
  pb::MapFrame frame(options);
  EXPECT_FALSE(frame.ready());
  EXPECT_THROW(frame.CameraToMap(Eigen::Isometry3d::Identity()), std::logic_error);
  const pb::GroundPlane plane = frame.AlignToGroundPlane(scene.points);
  ASSERT_TRUE(frame.ready());
  const Eigen::Vector3d true_up = scene.optical_to_gravity.linear().transpose() * Eigen::Vector3d::UnitZ();
  const double normal_error = std::acos(std::min(1.0, plane.normal.dot(true_up)));
  EXPECT_LT(normal_error, 1e-3) << "normal error " << normal_error << " rad";
  std::cout << "ground plane: normal error " << normal_error << " rad, height error "
            << std::abs(plane.offset - scene.height) << " m, inliers " << plane.inliers
            << ", rms " << plane.rms_m << " m\n";
  EXPECT_NEAR(plane.offset, scene.height, 1e-3);
  EXPECT_GE(plane.inliers, 1450u);
  EXPECT_LT(plane.inliers, 1700u);
  // The whole alignment: the camera's pose in the gravity frame equals the true one.
  const Eigen::Isometry3d camera_in_map = frame.CameraToMap(Eigen::Isometry3d::Identity());
  const double tilt_error = RotationError(camera_in_map.linear(), scene.optical_to_gravity.linear());
  EXPECT_LT(tilt_error, 1e-3) << "tilt error " << tilt_error << " rad";
  std::cout << "gravity alignment: camera tilt error " << tilt_error << " rad\n";
  EXPECT_LT((camera_in_map.translation() - scene.optical_to_gravity.translation()).norm(), 1e-3);
  // Roll and pitch of the body-aligned camera pose.
  const Eigen::Matrix3d body = pb::BodyPoseFromOptical(camera_in_map).linear();
  EXPECT_NEAR(std::asin(-body(2, 0)), scene.pitch, 1e-3);
  EXPECT_NEAR(std::atan2(body(2, 1), body(2, 2)), scene.roll, 1e-3);
  EXPECT_THROW(frame.AlignToGroundPlane(scene.points), std::logic_error);
}

TEST(MapFrame, GroundPlaneFitIsExactWithoutNoiseAndWallsAreNoGround) {
  // Walls 5 cm above the ground, so no wall point falls in the ground's inlier band.
  const TiltedScene scene(3, 0.0, 0.05);
  pb::GroundPlaneOptions options;
  options.set_expected_pitch_rad(0.35);
  const pb::GroundPlane plane = pb::FitGroundPlane(scene.points, options);
  const Eigen::Vector3d true_up = scene.optical_to_gravity.linear().transpose() * Eigen::Vector3d::UnitZ();
  EXPECT_LT((plane.normal - true_up).norm(), 1e-9);
  EXPECT_NEAR(plane.offset, scene.height, 1e-9);
  EXPECT_EQ(plane.inliers, 1500u);
  EXPECT_LT(plane.rms_m, 1e-9);
  // The walls alone (2800 of the 4600 points) are never taken for the ground.
  const Eigen::Matrix3Xd walls = scene.points.middleCols(1500, 2800);
  try {
    pb::FitGroundPlane(walls, options);
    FAIL() << "a wall was taken for the ground";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("ground plane: no plane"), std::string::npos) << e.what();
  }
  // Too few points.
  EXPECT_THROW(pb::FitGroundPlane(Eigen::Matrix3Xd::Zero(3, 2), options), std::runtime_error);
}

// ---------------------------------------------------------------------------------------------
// Umeyama, ATE, RPE

TEST(Umeyama, RecoversAKnownSimilarityTo1e9) {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> n(0, 1);
  Eigen::Matrix3Xd src(3, 50);
  for (Eigen::Index i = 0; i < src.cols(); ++i) src.col(i) = Eigen::Vector3d(n(rng), n(rng), n(rng)) * 2.0;
  const Eigen::Quaterniond q = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized();
  const Eigen::Matrix3d r = q.toRotationMatrix();
  const Eigen::Vector3d t(3.5, -1.25, 0.75);
  const double s = 1.7;
  const Eigen::Matrix3Xd dst = ((s * r) * src).colwise() + t;

  const pb::Similarity3 sim = pb::Umeyama(src, dst, true);
  std::cout << "umeyama: |R - R_true| = " << (sim.rotation - r).norm()
            << ", |t - t_true| = " << (sim.translation - t).norm()
            << " m, |s - s_true| = " << std::abs(sim.scale - s) << "\n";
  EXPECT_LT((sim.rotation - r).norm(), 1e-9);
  EXPECT_LT((sim.translation - t).norm(), 1e-9);
  EXPECT_NEAR(sim.scale, s, 1e-9);
  EXPECT_NEAR(sim.rotation.determinant(), 1.0, 1e-12);
  EXPECT_LT((sim.Apply(src) - dst).cwiseAbs().maxCoeff(), 1e-9);
  // Same as Eigen's implementation.
  const Eigen::Matrix4d eigen = Eigen::umeyama(src, dst, true);
  EXPECT_LT((sim.Matrix() - eigen).norm(), 1e-9);

  // Rigid: scale stays 1 and a rigid transform is recovered.
  const Eigen::Matrix3Xd rigid_dst = (r * src).colwise() + t;
  const pb::Similarity3 rigid = pb::Umeyama(src, rigid_dst, false);
  EXPECT_EQ(rigid.scale, 1.0);
  EXPECT_LT((rigid.rotation - r).norm(), 1e-9);
  EXPECT_LT((rigid.translation - t).norm(), 1e-9);

  // A mirrored target must still give a proper rotation (det +1).
  Eigen::Matrix3Xd mirrored = src;
  mirrored.row(2) *= -1;
  EXPECT_NEAR(pb::Umeyama(src, mirrored, false).rotation.determinant(), 1.0, 1e-12);

  // Degenerate input.
  Eigen::Matrix3Xd line(3, 4);
  line << 0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3;
  EXPECT_THROW(pb::Umeyama(line, line, false), std::invalid_argument);
  EXPECT_THROW(pb::Umeyama(src.leftCols(2), dst.leftCols(2), false), std::invalid_argument);
  EXPECT_THROW(pb::Umeyama(src, dst.leftCols(10), false), std::invalid_argument);
}

namespace {

// Ground truth: two squares in z = 0 (half sides 1 and 2 m) at 1 Hz, plus decoy samples 15 ms
// after each. The estimate: each point offset along z by +-a (inner) or +-b (outer) in a pattern
// whose cross-covariance with the ground truth vanishes (so the optimal alignment is the known
// rigid transform exactly), then moved by that transform, stamps 5 ms late, plus one unpaired
// sample. Hand-computed ATE: errors 4 x a and 4 x b.
struct AteFixture {
  double a = 0.01, b = 0.03;  // [m]
  pb::Trajectory gt, est;
  Eigen::Isometry3d est_from_gt;

  AteFixture() {
    est_from_gt = Eigen::Isometry3d::Identity();
    est_from_gt.linear() = Eigen::AngleAxisd(0.8, Eigen::Vector3d(0.2, -1, 0.5).normalized()).toRotationMatrix();
    est_from_gt.translation() = Eigen::Vector3d(4, -3, 1.5);
    const double corners[4][2] = {{1, 1}, {-1, 1}, {-1, -1}, {1, -1}};
    const double sign[4] = {+1, -1, +1, -1};
    int k = 0;
    for (double half : {1.0, 2.0}) {
      for (int c = 0; c < 4; ++c, ++k) {
        const int64_t t = 1000 * kSecond + k * kSecond;
        const Eigen::Vector3d p(half * corners[c][0], half * corners[c][1], 0);
        gt.push_back(Sample(t, p));
        gt.push_back(Sample(t + 15000000, Eigen::Vector3d(50, 50, 50)));  // decoy, further away
        const double dz = sign[c] * (half == 1.0 ? a : b);
        est.push_back(Sample(t + 5000000, est_from_gt * (p + Eigen::Vector3d(0, 0, dz)),
                             Eigen::Quaterniond(est_from_gt.linear())));
      }
    }
    est.push_back(Sample(1000 * kSecond + 20 * kSecond, Eigen::Vector3d(9, 9, 9)));  // no gt
  }
};

}  // namespace

TEST(Ate, PerturbedTrajectoryMatchesHandComputedValues) {
  const AteFixture f;
  const pb::AteResult ate = pb::EvaluateAte(f.gt, f.est);
  ASSERT_EQ(ate.pairs.size(), 8u);
  for (size_t k = 0; k < 8; ++k) {
    EXPECT_EQ(ate.pairs[k].gt_index, 2 * k);  // the nearest gt sample, never the decoy
    EXPECT_EQ(ate.pairs[k].est_index, k);
  }
  const double rmse = std::sqrt((4 * f.a * f.a + 4 * f.b * f.b) / 8);  // = sqrt(5e-4)
  EXPECT_NEAR(ate.error.rmse, rmse, 1e-9);
  EXPECT_NEAR(ate.error.rmse, 0.022360679774997897, 1e-9);
  EXPECT_NEAR(ate.error.mean, 0.02, 1e-9);
  EXPECT_NEAR(ate.error.median, 0.02, 1e-9);  // mean of the middle two (0.01, 0.03)
  EXPECT_NEAR(ate.error.max, 0.03, 1e-9);
  EXPECT_NEAR(ate.error.min, 0.01, 1e-9);
  EXPECT_NEAR(ate.error.std, 0.01, 1e-9);
  EXPECT_LT((ate.alignment.Matrix() - f.est_from_gt.inverse().matrix()).norm(), 1e-9);

  // Outside max_difference nothing pairs.
  pb::EvaluationOptions tight;
  tight.set_max_difference_s(0.004);
  EXPECT_THROW(pb::EvaluateAte(f.gt, f.est, tight), std::invalid_argument);
  // The offset compensates a known delay.
  tight.set_offset_s(-0.005);
  EXPECT_EQ(pb::EvaluateAte(f.gt, f.est, tight).pairs.size(), 8u);
}

TEST(Ate, ScaleIsEstimatedOnlyWhenAsked) {
  const Motion m;
  pb::Trajectory gt, est;
  for (int i = 0; i < 40; ++i) {
    const int64_t t = i * 100000000LL;
    gt.push_back(Sample(t, Eigen::Vector3d(std::cos(0.2 * i), std::sin(0.3 * i), 0.1 * i)));
    est.push_back(Sample(t, 0.5 * gt.back().position + Eigen::Vector3d(1, 2, 3)));
  }
  pb::EvaluationOptions options;
  options.set_with_scale(true);
  const pb::AteResult scaled = pb::EvaluateAte(gt, est, options);
  EXPECT_NEAR(scaled.alignment.scale, 2.0, 1e-9);
  EXPECT_LT(scaled.error.max, 1e-9);
  const pb::AteResult rigid = pb::EvaluateAte(gt, est);
  EXPECT_EQ(rigid.alignment.scale, 1.0);
  EXPECT_GT(rigid.error.rmse, 0.1);
}

TEST(Rpe, ConstantScaleDriftGivesKnownRelativeError) {
  pb::Trajectory gt, est;
  for (int i = 0; i <= 50; ++i) {  // 10 Hz for 5 s, 1 m/s along x
    const int64_t t = i * 100000000LL;
    gt.push_back(Sample(t, Eigen::Vector3d(0.1 * i, 0, 0)));
    est.push_back(Sample(t, Eigen::Vector3d(0.11 * i, 0, 0)));
  }
  pb::EvaluationOptions options;  // delta 1 s
  const pb::RpeResult rpe = pb::EvaluateRpe(gt, est, options);
  EXPECT_EQ(rpe.translation.count, 40u);  // pairs ending at the last pose are dropped (TUM)
  EXPECT_NEAR(rpe.translation.rmse, 0.1, 1e-9);
  EXPECT_NEAR(rpe.translation.max, 0.1, 1e-9);
  EXPECT_NEAR(rpe.rotation.max, 0.0, 1e-9);
  options.set_rpe_delta_unit(pb::EvaluationOptions::FRAMES);
  options.set_rpe_delta(1);
  const pb::RpeResult per_frame = pb::EvaluateRpe(gt, est, options);
  EXPECT_EQ(per_frame.translation.count, 49u);
  EXPECT_NEAR(per_frame.translation.mean, 0.01, 1e-9);

  // A globally transformed copy has no relative error.
  const AteFixture f;
  pb::Trajectory moved;
  for (const auto& s : gt) {
    const Eigen::Isometry3d p = f.est_from_gt * s.CameraToWorld();
    moved.push_back(Sample(s.stamp_ns, p.translation(), Eigen::Quaterniond(p.linear())));
  }
  const pb::RpeResult zero = pb::EvaluateRpe(gt, moved, pb::EvaluationOptions());
  EXPECT_LT(zero.translation.max, 1e-9);
  EXPECT_LT(zero.rotation.max, 1e-6);
}

TEST(Statistics, MedianAndStdLikeNumpy) {
  const pb::ErrorStatistics s = pb::ComputeStatistics({3, 1, 2});
  EXPECT_EQ(s.median, 2);
  EXPECT_NEAR(s.std, std::sqrt(2.0 / 3.0), 1e-15);
  EXPECT_EQ(pb::ComputeStatistics({4, 1, 3, 2}).median, 2.5);
  EXPECT_THROW(pb::ComputeStatistics({}), std::invalid_argument);
}

TEST(Options, ValidatedOnce) {
  pb::PoseBridgeOptions options;
  EXPECT_NO_THROW(pb::ValidateOptions(options));
  options.mutable_evaluation()->set_rpe_delta_unit(pb::EvaluationOptions::FRAMES);
  options.mutable_evaluation()->set_rpe_delta(1.5);
  EXPECT_THROW(pb::ValidateOptions(options), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// terrain ate

TEST(AteCli, JsonOutputAndErrors) {
  const std::string terrain = terrain::testing::BinDir() + "/terrain";
  const std::string dir = terrain::testing::FreshTempDir("pose_bridge").string();
  const AteFixture f;
  {
    std::ofstream gt(dir + "/groundtruth.txt");
    gt << "# ground truth\n";
    pb::WriteTrajectory(gt, f.gt);
    std::ofstream est(dir + "/trajectory.txt");
    pb::WriteTrajectory(est, f.est);
  }
  std::string out, err;
  int code = terrain::testing::RunCommand(
      {terrain, "ate", "--gt", dir + "/groundtruth.txt", "--est", dir + "/trajectory.txt", "--json"},
      &out, &err);
  ASSERT_EQ(code, 0) << err;
  const nlohmann::json j = nlohmann::json::parse(out);
  EXPECT_NEAR(j.at("rmse").get<double>(), 0.022360679774997897, 1e-9);
  EXPECT_NEAR(j.at("mean").get<double>(), 0.02, 1e-9);
  EXPECT_NEAR(j.at("median").get<double>(), 0.02, 1e-9);
  EXPECT_NEAR(j.at("max").get<double>(), 0.03, 1e-9);
  EXPECT_EQ(j.at("pairs").get<int>(), 8);

  // Text output.
  code = terrain::testing::RunCommand(
      {terrain, "ate", "--gt", dir + "/groundtruth.txt", "--est", dir + "/trajectory.txt",
       "--max-difference", "0.02"},
      &out, &err);
  ASSERT_EQ(code, 0) << err;
  EXPECT_NE(out.find("compared_pose_pairs 8 pairs"), std::string::npos) << out;
  EXPECT_NE(out.find("absolute_translational_error.rmse 0.022361 m"), std::string::npos) << out;

  // Bad input: exit 1 and the file and line in the message.
  terrain::testing::WriteTextFile(dir + "/bad.txt", "# x\n1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0 1\n");
  code = terrain::testing::RunCommand(
      {terrain, "ate", "--gt", dir + "/groundtruth.txt", "--est", dir + "/bad.txt"}, &out, &err);
  EXPECT_EQ(code, 1);
  EXPECT_NE(err.find(dir + "/bad.txt:3: expected 8 fields"), std::string::npos) << err;
  terrain::testing::WriteTextFile(dir + "/backwards.txt", "2.0 0 0 0 0 0 0 1\n1.0 0 0 0 0 0 0 1\n");
  code = terrain::testing::RunCommand(
      {terrain, "ate", "--gt", dir + "/backwards.txt", "--est", dir + "/trajectory.txt"}, &out, &err);
  EXPECT_EQ(code, 1);
  EXPECT_NE(err.find("backwards.txt:2: timestamp 1.000000000 s goes backwards"), std::string::npos) << err;
  terrain::testing::WriteTextFile(dir + "/empty.txt", "");
  code = terrain::testing::RunCommand(
      {terrain, "ate", "--gt", dir + "/groundtruth.txt", "--est", dir + "/empty.txt"}, &out, &err);
  EXPECT_EQ(code, 1);
  EXPECT_NE(err.find("empty.txt: no poses"), std::string::npos) << err;
  // No pairs within max_difference.
  code = terrain::testing::RunCommand({terrain, "ate", "--gt", dir + "/groundtruth.txt", "--est",
                                       dir + "/trajectory.txt", "--max-difference", "0.001"},
                                      &out, &err);
  EXPECT_EQ(code, 1);
  EXPECT_NE(err.find("stamp pairs within max_difference"), std::string::npos) << err;
  // Usage errors.
  EXPECT_EQ(terrain::testing::RunCommand({terrain, "ate", "--gt", dir + "/groundtruth.txt"}, &out, &err), 2);
  EXPECT_EQ(terrain::testing::RunCommand({terrain, "ate", "--gt", dir + "/groundtruth.txt", "--est",
                                          dir + "/trajectory.txt", "--max-difference", "-1"},
                                         &out, &err),
            2);
}
