// terrain-grid (restored from a snapshot of a hand-made map) and terrain-planner as separate
// processes; `terrain request` as the client: plans come back over DDS, with the documented
// statuses for bad requests, and a late client still gets a finished result.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "terrain/classes/catalogue.h"
#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/grid_server/grid_files.h"
#include "terrain/testing/process.h"

namespace terrain {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;
namespace oc = classes::outdoor;

std::string Bin(const std::string& name) { return testing::BinDir() + "/" + name; }
std::string Domain() { return std::to_string(testing::TestDomain()); }

class PlannerNodeTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(::testing::TempDir() + "/planner_node_test");
    fs::remove_all(*dir_);
    fs::create_directories(*dir_ + "/grid");
    // 6 m x 4.5 m: a lawn between start and goal, pavement around it.
    grid::ElevationGrid g;
    const int nx = static_cast<int>(6.0 / g.resolution()), ny = static_cast<int>(4.5 / g.resolution());
    for (int iy = 0; iy < ny; ++iy) {
      for (int ix = 0; ix < nx; ++ix) {
        const double x = g.CellCentreX(ix), y = g.CellCentreY(iy);
        const bool lawn = x > 1.5 && x < 4.5 && y > 0.6 && y < 3.9;
        g.SetCell({ix, iy}, static_cast<float>(0.005 * std::sin(5 * x)), lawn ? oc::kGrass : oc::kPavement);
      }
    }
    grid_server::WriteGridSnapshot(g, *dir_ + "/grid/" + grid_server::kSnapshotFileName);
  }
  static void TearDownTestSuite() { delete dir_; }

  void SetUp() override {
    grid_ = std::make_unique<testing::ChildProcess>(std::vector<std::string>{
        Bin("terrain-grid"), "--domain", Domain(), "--snapshot", *dir_ + "/grid"});
    ASSERT_TRUE(grid_->WaitForOutput("terrain-grid ready", 30s)) << grid_->ErrorOutput();
    planner_ = std::make_unique<testing::ChildProcess>(std::vector<std::string>{
        Bin("terrain-planner"), "--domain", Domain()});
    // The planner answers once it holds the map (it waits for the first tiles itself); give
    // the transient-local tiles a moment to arrive in full.
    const auto deadline = std::chrono::steady_clock::now() + 60s;
    while (planner_->ErrorOutput().find("ready") == std::string::npos && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(50ms);
    }
    std::this_thread::sleep_for(1500ms);
  }

  nlohmann::json Request(const std::vector<std::string>& extra, int expected_code) {
    std::vector<std::string> argv = {Bin("terrain"), "request", "--domain", Domain(), "--out", *dir_ + "/plan.json"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    std::string out, err;
    const int code = testing::RunCommand(argv, &out, &err, 240s);
    EXPECT_EQ(code, expected_code) << err << planner_->ErrorOutput();
    std::ifstream in(*dir_ + "/plan.json");
    nlohmann::json j;
    if (in) in >> j;
    return j;
  }

  static std::string* dir_;
  std::unique_ptr<testing::ChildProcess> grid_, planner_;
};
std::string* PlannerNodeTest::dir_ = nullptr;

TEST_F(PlannerNodeTest, PlansComeBackOverDdsWithFullStates) {
  const auto a = Request({"--id", "a1", "--start", "0.5,2.25,0", "--goal", "5.5,2.25,0"}, 0);
  ASSERT_EQ(a["status"], "ok") << a.dump();
  EXPECT_GT(a["length_m"].get<double>(), 6.0);             // around the lawn
  EXPECT_LT(a["class_probability"]["grass"].get<double>(), 0.35);
  EXPECT_GT(a["states"].size(), 10u);
  EXPECT_EQ(a["states"][0]["feet"].size(), 6u);
  EXPECT_FALSE(a["transitions"].empty());
  const auto b = Request({"--id", "b1", "--start", "0.5,2.25,0", "--goal", "5.5,2.25,0", "--geometric-only",
                          "--coarse-only"}, 0);
  ASSERT_EQ(b["status"], "ok");
  EXPECT_LT(b["length_m"].get<double>(), a["length_m"].get<double>());  // straight over the lawn
  EXPECT_GT(b["class_probability"]["grass"].get<double>(), 0.5);
  EXPECT_TRUE(!b.contains("states") || b["states"].empty());
}

TEST_F(PlannerNodeTest, BadRequestsGetStatusesAndTheServiceKeepsAnswering) {
  const auto outside = Request({"--id", "bad1", "--start", "0.5,2.25,0", "--goal", "80,2,0"}, 3);
  EXPECT_EQ(outside["status"], "invalid_request");
  EXPECT_EQ(outside["message"], "goal is outside the map");
  const auto nan = Request({"--id", "bad2", "--start", "nan,2.25,0", "--goal", "5,2,0"}, 3);
  EXPECT_EQ(nan["status"], "invalid_request");
  const auto fine = Request({"--id", "ok2", "--start", "0.5,0.3,0", "--goal", "5.5,0.3,0", "--coarse-only"}, 0);
  EXPECT_EQ(fine["status"], "ok");
}

TEST_F(PlannerNodeTest, LateClientStillGetsTheResult) {
  // The same id again: the planner does not plan twice; the transient-local result reaches
  // this new client.
  const auto first = Request({"--id", "late", "--start", "0.5,0.3,0", "--goal", "5.5,0.3,0", "--coarse-only"}, 0);
  ASSERT_EQ(first["status"], "ok");
  const auto again = Request({"--id", "late", "--start", "0.5,0.3,0", "--goal", "5.5,0.3,0", "--coarse-only"}, 0);
  EXPECT_EQ(again["status"], "ok");
  EXPECT_EQ(again["path"], first["path"]);
  EXPECT_NE(planner_->ErrorOutput().find("request late"), std::string::npos);
}

}  // namespace
}  // namespace terrain
