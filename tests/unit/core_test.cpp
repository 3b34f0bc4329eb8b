#include <gtest/gtest.h>

#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"

namespace terrain {
namespace {

std::vector<const char*> Args(std::initializer_list<const char*> list) { return list; }

TEST(CommandLineTest, ParsesOptionsFlagsAndDefaults) {
  CommandLine cli("prog", "test");
  cli.AddOption("rate", "HZ", "rate", "30");
  cli.AddOption("out", "DIR", "output");
  cli.AddFlag("fast", "go fast");
  auto args = Args({"prog", "--out", "/tmp/x", "--fast"});
  ASSERT_TRUE(cli.Parse(static_cast<int>(args.size()), args.data()));
  EXPECT_EQ(cli.Get("out"), "/tmp/x");
  EXPECT_DOUBLE_EQ(cli.GetDouble("rate"), 30.0);
  EXPECT_TRUE(cli.Flag("fast"));
}

TEST(CommandLineTest, InlineValueAndRepeated) {
  CommandLine cli("prog", "test");
  cli.AddRepeatedOption("maps", "DIR", "maps");
  cli.AddOption("seed", "N", "seed");
  auto args = Args({"prog", "--seed=7", "--maps", "a", "--maps", "b"});
  ASSERT_TRUE(cli.Parse(static_cast<int>(args.size()), args.data()));
  EXPECT_EQ(cli.GetInt("seed"), 7);
  EXPECT_EQ(cli.GetAll("maps"), (std::vector<std::string>{"a", "b"}));
}

TEST(CommandLineTest, UnknownOptionIsUsageError) {
  CommandLine cli("prog", "test");
  auto args = Args({"prog", "--nope"});
  testing::internal::CaptureStderr();
  EXPECT_FALSE(cli.Parse(static_cast<int>(args.size()), args.data()));
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(cli.exit_code(), 2);
  EXPECT_NE(err.find("unknown option '--nope'"), std::string::npos) << err;
}

TEST(CommandLineTest, MissingValueAndBadNumberNamed) {
  CommandLine cli("prog", "test");
  cli.AddOption("rate", "HZ", "rate");
  auto args = Args({"prog", "--rate"});
  testing::internal::CaptureStderr();
  EXPECT_FALSE(cli.Parse(static_cast<int>(args.size()), args.data()));
  EXPECT_NE(testing::internal::GetCapturedStderr().find("needs a value"), std::string::npos);

  CommandLine cli2("prog", "test");
  cli2.AddOption("rate", "HZ", "rate");
  auto args2 = Args({"prog", "--rate", "fast"});
  ASSERT_TRUE(cli2.Parse(static_cast<int>(args2.size()), args2.data()));
  try {
    cli2.GetDouble("rate");
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--rate: 'fast' is not a number"), std::string::npos);
  }
  EXPECT_THROW(cli2.Get("missing"), std::invalid_argument);
}

TEST(CommandLineTest, HelpAndVersionExitZero) {
  CommandLine cli("prog", "does things");
  cli.AddOption("rate", "HZ", "publish rate", "30");
  auto args = Args({"prog", "--help"});
  testing::internal::CaptureStdout();
  EXPECT_FALSE(cli.Parse(static_cast<int>(args.size()), args.data()));
  const std::string out = testing::internal::GetCapturedStdout();
  EXPECT_EQ(cli.exit_code(), 0);
  EXPECT_NE(out.find("--rate HZ"), std::string::npos);
  EXPECT_NE(out.find("(default: 30)"), std::string::npos);

  CommandLine cli2("prog", "x");
  auto args2 = Args({"prog", "--version"});
  testing::internal::CaptureStdout();
  EXPECT_FALSE(cli2.Parse(static_cast<int>(args2.size()), args2.data()));
  EXPECT_NE(testing::internal::GetCapturedStdout().find("terrain "), std::string::npos);
}

TEST(LoggingTest, ParsesLevelsAndRejectsUnknown) {
  EXPECT_EQ(log::ParseLevel("DEBUG"), log::Level::kDebug);
  EXPECT_EQ(log::ParseLevel("warn"), log::Level::kWarn);
  try {
    log::ParseLevel("loud");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown log level 'loud'"), std::string::npos);
  }
}

TEST(LoggingTest, LevelFiltersOutput) {
  log::SetLevel(log::Level::kWarn);
  testing::internal::CaptureStderr();
  log::Info("test") << "hidden";
  log::Warn("test") << "shown " << 42;
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(err.find("hidden"), std::string::npos);
  EXPECT_NE(err.find("WARN  [test] shown 42"), std::string::npos) << err;
  log::SetLevel(log::Level::kInfo);
}

}  // namespace
}  // namespace terrain
