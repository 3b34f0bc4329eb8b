#include <gtest/gtest.h>

#include <signal.h>
#include <sys/resource.h>
#include <unistd.h>

#include <atomic>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "terrain/core/atomic_file.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/core/parallel.h"
#include "terrain/core/resources.h"

namespace terrain {
namespace {

std::vector<const char*> Args(std::initializer_list<const char*> list) { return list; }

TEST(ParallelForTest, EveryItemRunsExactlyOnceOnAnyNumberOfThreads) {
  for (const int threads : {1, 2, 7, 64}) {
    for (const size_t n : {size_t{0}, size_t{1}, size_t{5}, size_t{1000}}) {
      std::vector<int> runs(n, 0);
      ParallelFor(n, threads, [&](size_t i) { ++runs[i]; });
      EXPECT_EQ(runs, std::vector<int>(n, 1)) << threads << " threads, " << n << " items";
    }
  }
}

TEST(ParallelForTest, AnExceptionReachesTheCallerAfterEveryThreadStopped) {
  for (const int threads : {1, 4}) {
    std::atomic<int> started{0};
    try {
      ParallelFor(200, threads, [&](size_t i) {
        ++started;
        if (i == 17) throw std::runtime_error("item 17 failed");
      });
      ADD_FAILURE() << "no exception with " << threads << " threads";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "item 17 failed");
    }
    // One thread stops at the failing item; with more, items already taken may be skipped.
    if (threads == 1) {
      EXPECT_EQ(started.load(), 18);
    }
  }
}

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

// The build tree has the installed layout: build/tests/../share/terrain links to deploy/.
TEST(ResourcesTest, FoundRelativeToTheExecutableOrThroughTheEnvironment) {
  ::unsetenv("TERRAIN_SHARE_DIR");
  const std::string share = ShareDirectory();
  EXPECT_EQ(std::filesystem::path(share).filename(), "terrain");
  EXPECT_EQ(std::filesystem::path(share).parent_path().filename(), "share");
  EXPECT_TRUE(std::filesystem::exists(ResourcePath("robots/messor2.pbtxt"))) << share;
  EXPECT_TRUE(std::filesystem::exists(ResourcePath("dds/profiles.xml"))) << share;
  ::setenv("TERRAIN_SHARE_DIR", "/opt/elsewhere/share/terrain", 1);
  EXPECT_EQ(ResourcePath("config/grid.pbtxt"), "/opt/elsewhere/share/terrain/config/grid.pbtxt");
  ::setenv("TERRAIN_SHARE_DIR", "", 1);  // empty: as if unset
  EXPECT_EQ(ShareDirectory(), share);
  ::unsetenv("TERRAIN_SHARE_DIR");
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

// --- Checked and atomic file writes --------------------------------------------------------

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::string ScratchDir(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "/core_test_" + name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

// Expects `call` to throw FileError whose message holds every one of `parts`.
template <typename F>
void ExpectFileError(F call, std::initializer_list<std::string> parts) {
  try {
    call();
    ADD_FAILURE() << "no FileError";
  } catch (const FileError& e) {
    for (const auto& p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
}

TEST(AtomicFileTest, ReplacesTheTargetAndLeavesNoTemporaryFile) {
  const std::string dir = ScratchDir("replace");
  const std::string path = dir + "/state.pb";
  WriteFileAtomically(path, "first");
  EXPECT_EQ(ReadAll(path), "first");
  {
    AtomicFile file(path);
    file.stream() << "second " << 2;
    file.Write(" and bytes");
    EXPECT_TRUE(std::filesystem::exists(TempPathFor(path)));
    EXPECT_EQ(ReadAll(path), "first");  // not before Commit()
    file.Commit();
  }
  EXPECT_EQ(ReadAll(path), "second 2 and bytes");
  EXPECT_FALSE(std::filesystem::exists(TempPathFor(path)));
  // A large piece through the stream (bypasses the buffer) keeps the order.
  std::string big(200000, 'x');
  big[0] = 'a';
  big.back() = 'z';
  {
    AtomicFile file(path);
    file.stream() << "head:";
    file.stream().write(big.data(), static_cast<std::streamsize>(big.size()));
    file.stream() << ":tail";
    file.Commit();
  }
  EXPECT_EQ(ReadAll(path), "head:" + big + ":tail");
}

TEST(AtomicFileTest, AbandonedWriteKeepsThePreviousFileAndRemovesTheTemporary) {
  const std::string dir = ScratchDir("abandon");
  const std::string path = dir + "/grid_snapshot.pb";
  WriteFileAtomically(path, "good");
  try {
    AtomicFile file(path);
    file.stream() << "half a snap";
    throw std::runtime_error("serializer gave up");
  } catch (const std::runtime_error&) {
  }
  EXPECT_EQ(ReadAll(path), "good");
  EXPECT_FALSE(std::filesystem::exists(TempPathFor(path)));
  // A stale temporary file from a crash is replaced.
  std::ofstream(TempPathFor(path)) << "stale garbage from a killed process";
  WriteFileAtomically(path, "new");
  EXPECT_EQ(ReadAll(path), "new");
  EXPECT_FALSE(std::filesystem::exists(TempPathFor(path)));
}

TEST(AtomicFileTest, ErrorsNameTheFileAndTheOsError) {
  // /dev/full: every write fails with ENOSPC, like a full disk.
  OutputFile full("/dev/full");
  ExpectFileError([&] { full.Write("x", 1); }, {"/dev/full: write failed at byte 0", "No space left on device"});
  const std::string missing = ::testing::TempDir() + "/core_test_no_such_dir/octree.ot";
  ExpectFileError([&] { AtomicFile file(missing); },
                  {missing + " not written", "octree.ot.tmp: cannot open for writing", "No such file or directory",
                   "the previous file, if any, is kept"});
  ExpectFileError([&] { SyncDirectory(::testing::TempDir() + "/core_test_no_such_dir"); },
                  {"core_test_no_such_dir", "No such file or directory"});
  EXPECT_EQ(DirectoryOf("a/b/c.pb"), "a/b");
  EXPECT_EQ(DirectoryOf("c.pb"), ".");
  EXPECT_EQ(DirectoryOf("/c.pb"), "/");
}

// A file-size limit (RLIMIT_FSIZE) makes writes fail mid-file with EFBIG, as a disk filling
// up does with ENOSPC: the error is reported, the previous file stays, no temporary remains.
TEST(AtomicFileTest, WriteFailingMidFileKeepsThePreviousFile) {
  const std::string dir = ScratchDir("limit");
  const std::string path = dir + "/octree.ot";
  WriteFileAtomically(path, "previous snapshot");
  rlimit old_limit{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old_limit), 0);
  rlimit limit = old_limit;
  limit.rlim_cur = 100000;  // [bytes]
  struct sigaction ignore {}, old_action {};
  ignore.sa_handler = SIG_IGN;
  sigemptyset(&ignore.sa_mask);
  ASSERT_EQ(sigaction(SIGXFSZ, &ignore, &old_action), 0);
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &limit), 0);
  std::string message;
  try {
    AtomicFile file(path);
    for (int i = 0; i < 20000 && file.stream(); ++i) file.stream() << "line " << i << " of a big octree\n";
    file.Commit();
  } catch (const FileError& e) {
    message = e.what();
  }
  setrlimit(RLIMIT_FSIZE, &old_limit);
  sigaction(SIGXFSZ, &old_action, nullptr);
  EXPECT_NE(message.find(path + " not written"), std::string::npos) << message;
  EXPECT_NE(message.find("octree.ot.tmp: write failed at byte"), std::string::npos) << message;
  EXPECT_NE(message.find(std::strerror(EFBIG)), std::string::npos) << message;
  EXPECT_EQ(ReadAll(path), "previous snapshot");
  EXPECT_FALSE(std::filesystem::exists(TempPathFor(path)));
}

}  // namespace
}  // namespace terrain
