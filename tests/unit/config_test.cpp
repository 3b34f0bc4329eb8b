#include <gtest/gtest.h>

#include <fstream>

#include "common/config/logging_options.pb.h"
#include "common/transport/transport_options.pb.h"
#include "terrain/config/options_file.h"

namespace terrain {
namespace {

std::string WriteFile(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

std::string ErrorOf(const std::string& path) {
  transport::TransportOptions options;
  try {
    config::LoadTextFile(path, &options);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ConfigTest, LoadsValuesOverDefaults) {
  const auto path = WriteFile("ok.pbtxt", "# comment\ndomain_id: 17\n");
  const auto options = config::LoadOptions<transport::TransportOptions>(path);
  EXPECT_EQ(options.domain_id(), 17);
  EXPECT_EQ(options.participant_profile(), "terrain_participant");  // default kept
}

TEST(ConfigTest, RangeViolationNamesFileLineAndField) {
  const auto path = WriteFile("range.pbtxt", "participant_name: \"x\"\n\n  domain_id: 300\n");
  EXPECT_EQ(ErrorOf(path), path + ":3:3: field 'domain_id': 300 is above the maximum 232");
}

TEST(ConfigTest, NegativeBelowMinimum) {
  const auto path = WriteFile("neg.pbtxt", "domain_id: -1\n");
  EXPECT_EQ(ErrorOf(path), path + ":1:1: field 'domain_id': -1 is below the minimum 0");
}

TEST(ConfigTest, EmptyRequiredStringNamed) {
  const auto path = WriteFile("empty.pbtxt", "participant_profile: \"\"\n");
  EXPECT_EQ(ErrorOf(path), path + ":1:1: field 'participant_profile': must not be empty");
}

TEST(ConfigTest, UnknownFieldAndSyntaxErrorNamed) {
  const auto unknown = WriteFile("unknown.pbtxt", "domain_id: 3\nbogus: 1\n");
  const std::string e1 = ErrorOf(unknown);
  EXPECT_NE(e1.find(unknown + ":2:"), std::string::npos) << e1;
  EXPECT_NE(e1.find("bogus"), std::string::npos) << e1;

  const auto syntax = WriteFile("syntax.pbtxt", "domain_id: \"three\"\n");
  const std::string e2 = ErrorOf(syntax);
  EXPECT_NE(e2.find(syntax + ":1:"), std::string::npos) << e2;
}

TEST(ConfigTest, MissingFileNamed) {
  EXPECT_EQ(ErrorOf("/nonexistent/x.pbtxt"), "/nonexistent/x.pbtxt: cannot open options file");
}

TEST(ConfigTest, ValidateChecksProgrammaticValues) {
  config::LoggingOptions options;
  options.set_progress_period_s(-2);
  try {
    config::Validate(options, "logging");
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(std::string(e.what()),
              "logging: field 'progress_period_s': -2 is below the minimum 0 [s]");
  }
}

TEST(ConfigTest, NanRejected) {
  config::LoggingOptions options;
  try {
    config::ParseText("progress_period_s: nan\n", "nan.pbtxt", &options);
    FAIL() << "NaN accepted";
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(std::string(e.what()), "nan.pbtxt:1:1: field 'progress_period_s': is NaN");
  }
}

TEST(ConfigTest, PrintsDefaults) {
  transport::TransportOptions options;
  const std::string text = config::ToText(options);
  EXPECT_NE(text.find("participant_profile: \"terrain_participant\""), std::string::npos) << text;
  EXPECT_NE(text.find("domain_id: 0"), std::string::npos) << text;
}

}  // namespace
}  // namespace terrain
