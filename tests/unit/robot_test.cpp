#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "terrain/core/resources.h"
#include "terrain/config/options_file.h"
#include "terrain/robot/robot.h"

namespace terrain {
namespace {

const std::string kMessor = terrain::ResourcePath("robots/messor2.pbtxt");

TEST(RobotTest, LoadsMessorDescription) {
  const robot::Robot robot = robot::Robot::Load(kMessor);
  EXPECT_EQ(robot.description().name(), "messor2");
  EXPECT_DOUBLE_EQ(robot.description().body().length(), 0.299);
  EXPECT_DOUBLE_EQ(robot.description().limits().max_ground_clearance(), 0.29);
  EXPECT_DOUBLE_EQ(robot.leg(4).hip().y(), -0.109);
  EXPECT_EQ(robot.leg(2).description().name(), "left_rear");
}

TEST(RobotTest, ForwardOfInverseIsIdentityOverTheWorkspace) {
  const robot::Robot robot = robot::Robot::Load(kMessor);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int reachable = 0;
  for (int leg = 0; leg < robot::kLegCount; ++leg) {
    const auto& k = robot.leg(leg);
    for (int i = 0; i < 2000; ++i) {
      const robot::JointAngles q{u(rng) * 1.2, u(rng) * 1.2, -0.2 - std::abs(u(rng)) * 2.3};
      const Eigen::Vector3d foot = k.Forward(q);
      const robot::IkResult ik = k.Inverse(foot);
      ASSERT_NE(ik.status, robot::IkStatus::kOutOfReach) << "leg " << leg;
      if (ik.status != robot::IkStatus::kOk) continue;
      ++reachable;
      EXPECT_LT((k.Forward(ik.angles) - foot).norm(), 1e-9);
      EXPECT_NEAR(ik.angles.coxa, q.coxa, 1e-9);
      EXPECT_NEAR(ik.angles.femur, q.femur, 1e-9);
      EXPECT_NEAR(ik.angles.tibia, q.tibia, 1e-9);
    }
  }
  EXPECT_GT(reachable, 10000);
}

TEST(RobotTest, UnreachableIsAnAnswer) {
  const robot::Robot robot = robot::Robot::Load(kMessor);
  const auto& k = robot.leg(1);
  const robot::IkResult far = k.Inverse(k.hip() + Eigen::Vector3d(0, 0.6, 0));
  EXPECT_EQ(far.status, robot::IkStatus::kOutOfReach);
  const robot::IkResult nan = k.Inverse(Eigen::Vector3d(NAN, 0, 0));
  EXPECT_EQ(nan.status, robot::IkStatus::kOutOfReach);
  // Behind the hip, across the body: geometrically reachable, outside the coxa limits.
  const robot::IkResult behind = k.Inverse(k.hip() + Eigen::Vector3d(0, -0.2, -0.1));
  EXPECT_EQ(behind.status, robot::IkStatus::kJointLimit);
  EXPECT_LT(k.KinematicMargin(k.hip() + Eigen::Vector3d(0, 0.6, 0)), 0.0);
}

TEST(RobotTest, KinematicMarginLargestNearNominal) {
  const robot::Robot robot = robot::Robot::Load(kMessor);
  const auto& k = robot.leg(0);
  const Eigen::Vector3d nominal = robot.NominalFoot(0);
  const double at_nominal = k.KinematicMargin(nominal);
  EXPECT_GT(at_nominal, 0.02);
  const Eigen::Vector3d outward = (nominal - k.hip()).normalized();
  EXPECT_LT(k.KinematicMargin(nominal + 0.12 * outward), at_nominal);
  EXPECT_LT(k.KinematicMargin(nominal + 0.12 * outward), 0.05);
}

TEST(RobotTest, BodyPoseRotationOrder) {
  robot::BodyPose pose{1, 2, 0.1, 0, 0, M_PI / 2};
  const Eigen::Vector3d p = pose.ToIsometry() * Eigen::Vector3d(1, 0, 0);
  EXPECT_NEAR(p.x(), 1, 1e-12);
  EXPECT_NEAR(p.y(), 3, 1e-12);
  EXPECT_NEAR(p.z(), 0.1, 1e-12);
}

TEST(RobotTest, BadDescriptionsAreClearErrors) {
  robot::RobotDescription d = config::LoadOptions<robot::RobotDescription>(kMessor);
  robot::RobotDescription five = d;
  five.mutable_legs()->RemoveLast();
  try {
    robot::Robot r(five);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "robot 'messor2': expected 6 legs, got 5");
  }
  robot::RobotDescription swapped = d;
  swapped.mutable_legs(1)->set_name("right_middle");
  try {
    robot::Robot r(swapped);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("leg 1: expected name 'left_middle'"), std::string::npos);
  }
  robot::RobotDescription unreachable = d;
  unreachable.mutable_legs(3)->mutable_nominal_foot()->set_y(-0.5);
  try {
    robot::Robot r(unreachable);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("leg 3 (right_front): nominal_foot is not reachable"),
              std::string::npos) << e.what();
  }
  const std::string path = ::testing::TempDir() + "/bad_robot.pbtxt";
  {
    std::ifstream in(kMessor);
    std::ofstream out(path);
    std::string line;
    while (std::getline(in, line)) {
      out << (line.rfind("foot_radius:", 0) == 0 ? "foot_radius: -0.1" : line) << "\n";
    }
  }
  try {
    robot::Robot::Load(path);
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), path + ":6:1: field 'foot_radius': -0.1 is below the minimum 0 [m]");
  }
}

}  // namespace
}  // namespace terrain
