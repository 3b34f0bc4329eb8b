// The umbrella tool as a user runs it: exit codes and messages.
#include <gtest/gtest.h>

#include <fstream>

#include "terrain/testing/files.h"
#include "terrain/testing/process.h"

namespace terrain {
namespace {

std::string Terrain() { return testing::BinDir() + "/terrain"; }

TEST(CliTest, VersionAndHelp) {
  std::string out, err;
  EXPECT_EQ(testing::RunCommand({Terrain(), "--version"}, &out, &err), 0);
  EXPECT_EQ(out.rfind("terrain ", 0), 0u) << out;
  EXPECT_EQ(testing::RunCommand({Terrain(), "--help"}, &out, &err), 0);
  EXPECT_NE(out.find("config"), std::string::npos);
  EXPECT_EQ(testing::RunCommand({Terrain(), "nonsense"}, &out, &err), 2);
  EXPECT_NE(err.find("unknown subcommand 'nonsense'"), std::string::npos);
}

TEST(CliTest, ConfigCheckNamesFileLineAndField) {
  const std::string path = ::testing::TempDir() + "/bad_transport.pbtxt";
  std::ofstream(path) << "domain_id: 12\nparticipant_profile: \"\"\n";
  std::string out, err;
  const int code = testing::RunCommand(
      {Terrain(), "config", "--message", "terrain.transport.TransportOptions", path}, &out, &err);
  EXPECT_EQ(code, 1);
  EXPECT_NE(err.find(path + ":2:1: field 'participant_profile': must not be empty"), std::string::npos)
      << err;
}

TEST(CliTest, ShippedConfigFilesAreValid) {
  std::string out, err;
  const std::string file = testing::SourceDir() + "/deploy/config/transport.pbtxt";
  EXPECT_EQ(testing::RunCommand({Terrain(), "config", "--message",
                                 "terrain.transport.TransportOptions", file}, &out, &err), 0)
      << err;
}

TEST(CliTest, TopicsListsEveryTopic) {
  std::string out, err;
  ASSERT_EQ(testing::RunCommand({Terrain(), "topics"}, &out, &err), 0);
  for (const char* topic : {"terrain/frames", "terrain/camera_pose", "terrain/block_features",
                            "terrain/block_labels", "terrain/grid_tiles", "terrain/plan_request",
                            "terrain/plan_result", "terrain/heartbeat"}) {
    EXPECT_NE(out.find(topic), std::string::npos) << topic;
  }
}

// `terrain latency`: bad arguments are refused before DDS starts; on an empty domain it ends after
// --duration with an empty JSON summary (the figures themselves: latency_test, and
// robot_workstation_test reads them from a running pipeline).
TEST(CliTest, LatencyRefusesBadWindowsAndEndsAfterItsDuration) {
  std::string out, err;
  EXPECT_EQ(testing::RunCommand({Terrain(), "latency", "--window", "0"}, &out, &err), 2);
  EXPECT_NE(err.find("--window > 0"), std::string::npos) << err;
  ASSERT_EQ(testing::RunCommand({Terrain(), "latency", "--domain", "189", "--duration", "0.5", "--json"}, &out, &err),
            0)
      << err;
  EXPECT_EQ(out.rfind("{\"tiles\": 0, \"skipped_older\": 0,", 0), 0u) << out;
  EXPECT_NE(out.find("\"frame_to_labelled_tile\": {\"n\": 0,"), std::string::npos) << out;
}

// `terrain digest --diff`: two maps of the same frames agree voxel by voxel; a map of fewer
// frames is reported as differing (voxels only in the longer map, statistics, log-odds).
TEST(CliTest, DigestDiffSaysWhereTwoOctreesDiffer) {
  const std::string dir = testing::FreshTempDir("cli_digest_diff").string();
  std::string out, err;
  ASSERT_EQ(testing::RunCommand({Terrain(), "sim", "--scene", "campus", "--seed", "4", "--frames", "6", "--size-x",
                                 "6", "--size-y", "6", "--out", dir + "/dataset"},
                                &out, &err),
            0)
      << err;
  for (const auto& [name, frames] : {std::pair<std::string, std::string>{"a", "0"}, {"b", "0"}, {"c", "3"}}) {
    ASSERT_EQ(testing::RunCommand({Terrain(), "map", "--dataset", dir + "/dataset", "--out", dir + "/" + name,
                                   "--max-frames", frames, "--progress-period", "0"},
                                  &out, &err),
              0)
        << err;
  }
  const auto diff = [&](const std::string& a, const std::string& b) {
    std::string text, error;
    EXPECT_EQ(testing::RunCommand({Terrain(), "digest", "--octree", dir + "/" + a, "--diff", dir + "/" + b}, &text,
                                  &error),
              0)
        << error;
    return text;
  };
  const std::string same = diff("a", "b");
  EXPECT_NE(same.find("only_in_first 0\n"), std::string::npos) << same;
  EXPECT_NE(same.find("statistics_differ 0\n"), std::string::npos) << same;
  EXPECT_NE(same.find("labels_differ 0\n"), std::string::npos) << same;
  EXPECT_NE(same.find("log_odds_differs 0\n"), std::string::npos) << same;
  const std::string fewer = diff("a", "c");  // a has every frame, c the first three
  EXPECT_EQ(fewer.find("only_in_first 0\n"), std::string::npos) << fewer;
  EXPECT_EQ(fewer.find("statistics_differ 0\n"), std::string::npos) << fewer;
  EXPECT_NE(fewer.find("only_in_second 0\n"), std::string::npos) << fewer;  // c's voxels are all in a
  // --diff compares octrees only.
  EXPECT_EQ(testing::RunCommand({Terrain(), "digest", "--diff", dir + "/a"}, &out, &err), 2);
  EXPECT_NE(err.find("--diff needs --octree"), std::string::npos) << err;
}

}  // namespace
}  // namespace terrain
