// The umbrella tool as a user runs it: exit codes and messages.
#include <gtest/gtest.h>

#include <fstream>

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

}  // namespace
}  // namespace terrain
