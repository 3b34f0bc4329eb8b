// deploy/terrain-launch with real services: it starts the services of a launch
// file, restarts one killed with SIGKILL (a new process that heartbeats again on the domain),
// stops them all on SIGTERM, and refuses bad launch files with messages naming the problem;
// and deploy/dds/clean-stale-shm.py removes the shared-memory files of dead processes only.
#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <regex>
#include <set>
#include <thread>

#include "terrain/testing/process.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/subscriber.h"
#include "terrain/transport/topics.h"
#include "terrain_idl/terrain_system.h"

namespace terrain {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

std::string Dir() { return ::testing::TempDir() + "/launcher_test"; }
std::string Launcher() { return testing::SourceDir() + "/deploy/terrain-launch"; }

std::vector<std::string> LaunchCommand(const std::string& launch_file, std::vector<std::string> extra = {}) {
  std::vector<std::string> argv = {Launcher(), "--launch", launch_file, "--bin-dir", testing::BinDir(),
                                   "--state-dir", Dir() + "/state", "--stop-timeout", "20"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return argv;
}

std::string WriteFile(const std::string& name, const std::string& text) {
  fs::create_directories(Dir());
  const std::string path = Dir() + "/" + name;
  std::ofstream(path) << text;
  return path;
}

// The pid in the launcher's last "started NAME (pid N)" line, or 0.
int StartedPid(const std::string& output, const std::string& name) {
  const std::regex line("started " + name + " \\(pid ([0-9]+)\\)");
  int pid = 0;
  for (auto it = std::sregex_iterator(output.begin(), output.end(), line); it != std::sregex_iterator(); ++it) {
    pid = std::stoi((*it)[1]);
  }
  return pid;
}

class LauncherTest : public ::testing::Test {
 protected:
  void SetUp() override {
    transport::TransportOptions options;
    options.set_domain_id(testing::TestDomain());
    participant_ = std::make_unique<transport::Participant>(options);
    heartbeats_ = std::make_unique<transport::Subscriber<msg::system::Heartbeat>>(
        *participant_, transport::topics::kHeartbeat, [this](const msg::system::Heartbeat& h, const transport::SampleMeta&) {
          std::lock_guard<std::mutex> lock(mutex_);
          pids_[h.service()].insert(static_cast<int>(h.pid()));
        });
  }
  bool WaitForHeartbeat(const std::string& service, int pid, std::chrono::seconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        if (pids_[service].count(pid)) return true;
      }
      std::this_thread::sleep_for(100ms);
    }
    return false;
  }

  std::unique_ptr<transport::Participant> participant_;
  std::unique_ptr<transport::Subscriber<msg::system::Heartbeat>> heartbeats_;
  std::mutex mutex_;
  std::map<std::string, std::set<int>> pids_;
};

TEST_F(LauncherTest, RestartsAKilledServiceAndStopsAllOnSigterm) {
  const std::string domain = std::to_string(testing::TestDomain());
  const std::string launch = WriteFile("two_services.json", R"({
  "description": "launcher test",
  "defaults": {"GRID_CONFIG": "${TERRAIN_CONFIG_DIR}/grid.pbtxt"},
  "services": [
    {"name": "grid", "command": ["terrain-grid", "--domain", ")" + domain + R"(", "--config", "${GRID_CONFIG}",
      "--snapshot", "${TERRAIN_STATE_DIR}/grid"]},
    {"name": "planner", "command": ["terrain-planner", "--domain", ")" + domain + R"("]}
  ]
})");
  testing::ChildProcess launcher(LaunchCommand(launch));
  ASSERT_TRUE(launcher.WaitForOutput("started planner", 30s)) << launcher.Output() << launcher.ErrorOutput();
  const int grid_pid = StartedPid(launcher.Output(), "grid");
  ASSERT_GT(grid_pid, 0) << launcher.Output();
  ASSERT_TRUE(WaitForHeartbeat("terrain-grid", grid_pid, 30s)) << launcher.Output();

  ASSERT_EQ(::kill(grid_pid, SIGKILL), 0);
  ASSERT_TRUE(launcher.WaitForOutput("grid exited (signal 9)", 10s)) << launcher.Output();
  ASSERT_TRUE(launcher.WaitForOutput("restart 1 in 1.0 s", 5s)) << launcher.Output();
  int restarted_pid = 0;
  for (int i = 0; i < 100 && restarted_pid == 0; ++i) {
    const int pid = StartedPid(launcher.Output(), "grid");
    if (pid != grid_pid) restarted_pid = pid;
    std::this_thread::sleep_for(100ms);
  }
  ASSERT_GT(restarted_pid, 0) << launcher.Output();
  EXPECT_TRUE(WaitForHeartbeat("terrain-grid", restarted_pid, 30s)) << launcher.Output();
  EXPECT_TRUE(fs::exists(Dir() + "/state/logs/grid.log"));
  // The killed grid's shared-memory files were removed before the restart.
  EXPECT_TRUE(std::regex_search(launcher.Output(), std::regex("clean-stale-shm: removed [1-9][0-9]* stale")))
      << launcher.Output();

  launcher.Signal(SIGTERM);
  EXPECT_EQ(launcher.Wait(60s), 0) << launcher.Output();
  EXPECT_NE(launcher.Output().find("stopped grid (exit code 0)"), std::string::npos) << launcher.Output();
  EXPECT_NE(launcher.Output().find("stopped planner (exit code 0)"), std::string::npos) << launcher.Output();
  EXPECT_NE(::kill(restarted_pid, 0), 0);  // gone
}

TEST_F(LauncherTest, ListExpandsVariablesAndReplicas) {
  const std::string launch = WriteFile("replicas.json", R"({
  "defaults": {"EXTRA": "--log-level debug", "N": "3"},
  "services": [{"name": "classifier", "replicas": "${N}",
    "command": ["terrain-classifier", "--replica-index", "${REPLICA_INDEX}", "--replica-count", "${REPLICA_COUNT}",
                {"split": "${EXTRA}"}]}]
})");
  std::string out, err;
  ASSERT_EQ(testing::RunCommand(LaunchCommand(launch, {"--list", "--set", "N=2"}), &out, &err), 0) << err;
  EXPECT_NE(out.find("classifier.0: " + testing::BinDir() + "/terrain-classifier --replica-index 0 --replica-count 2 "
                     "--log-level debug"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("classifier.1: "), std::string::npos) << out;
  EXPECT_EQ(out.find("classifier.2: "), std::string::npos) << out;
}

TEST_F(LauncherTest, BadLaunchFilesAreClearErrors) {
  struct Case {
    std::string text, expected;
  };
  const std::vector<Case> cases = {
      {"{\"services\": [", "not JSON"},
      {"{\"services\": []}", "non-empty \"services\" list"},
      {R"({"services": [{"name": "a", "command": ["terrain-grid", "${NOPE}"]}]})", "${NOPE} is not defined"},
      {R"({"services": [{"name": "a", "command": ["no-such-program"]}]})", "no-such-program not found"},
      {R"({"services": [{"name": "a", "command": ["terrain-grid"]}, {"name": "a", "command": ["terrain-grid"]}]})",
       "defined twice"},
      {R"({"services": [{"name": "a", "restart": "sometimes", "command": ["terrain-grid"]}]})",
       "restart must be"},
  };
  for (size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE(cases[i].text);
    const std::string launch = WriteFile("bad" + std::to_string(i) + ".json", cases[i].text);
    std::string out, err;
    EXPECT_EQ(testing::RunCommand(LaunchCommand(launch, {"--list"}), &out, &err), 2);
    EXPECT_NE(err.find(cases[i].expected), std::string::npos) << err;
    EXPECT_NE(err.find(launch), std::string::npos) << err;
  }
  std::string out, err;
  const std::string good = WriteFile("good.json", R"({"services": [{"name": "a", "command": ["terrain-grid"]}]})");
  EXPECT_EQ(testing::RunCommand(LaunchCommand(good, {"--list", "--only", "b"}), &out, &err), 2);
  EXPECT_NE(err.find("--only: no service b"), std::string::npos) << err;
}

// The launch files shipped in deploy/launch resolve (every variable defined, every program built).
TEST_F(LauncherTest, ShippedLaunchFilesResolve) {
  for (const char* name : {"single_host", "robot", "workstation"}) {
    SCOPED_TRACE(name);
    std::string out, err;
    EXPECT_EQ(testing::RunCommand(LaunchCommand(testing::SourceDir() + "/deploy/launch/" + name + ".json",
                                                {"--list", "--set", "WORKSTATION_IP=10.0.0.2"}),
                                  &out, &err),
              0)
        << err;
    EXPECT_NE(out.find(": "), std::string::npos) << out;
  }
}

std::string CleanStaleShm() { return testing::SourceDir() + "/deploy/dds/clean-stale-shm.py"; }

// The /dev/shm files a process has mapped (from /proc/PID/maps).
std::set<std::string> MappedShmFiles(int pid) {
  std::set<std::string> files;
  std::ifstream maps("/proc/" + std::to_string(pid) + "/maps");
  for (std::string line; std::getline(maps, line);) {
    const size_t at = line.find("/dev/shm/");
    if (at != std::string::npos) files.insert(line.substr(at));
  }
  return files;
}

// Fake Fast DDS files in a directory: a group that a live process holds open, one whose lock a
// live process holds, and dead groups (one without its lock files, one with a free lock, a lone
// mutex). Only the dead ones are removed, each with all its files; other files are left.
TEST(CleanStaleShmTest, RemovesOnlyTheFilesOfDeadProcesses) {
  fs::remove_all(Dir() + "/shm");
  fs::create_directories(Dir() + "/shm");
  const std::string dir = fs::canonical(Dir() + "/shm").string();  // as the script prints it
  const std::vector<std::string> open_group = {"fastrtps_port11111", "fastrtps_port11111_el",
                                               "sem.fastrtps_port11111_mutex"};
  const std::vector<std::string> locked_group = {"fastrtps_0123456789abcdef", "fastrtps_0123456789abcdef_el"};
  const std::vector<std::string> dead = {"fastrtps_port22222", "sem.fastrtps_port22222_mutex",
                                         "fastrtps_fedcba9876543210", "fastrtps_fedcba9876543210_el",
                                         "sem.fastrtps_port33333_mutex"};
  const std::vector<std::string> unrelated = {"other_segment", "fastrtps_portX", "terrain_fuzz_1"};
  for (const auto* group : {&open_group, &locked_group, &dead, &unrelated}) {
    for (const std::string& name : *group) std::ofstream(dir + "/" + name) << "x";
  }
  testing::ChildProcess holder({"/bin/sh", "-c", "echo ready; exec sleep 60 < " + dir + "/fastrtps_port11111"});
  testing::ChildProcess locker({"/usr/bin/python3", "-c",
                                "import fcntl, sys, time\n"
                                "f = open(sys.argv[1], 'ab'); fcntl.flock(f, fcntl.LOCK_EX)\n"
                                "print('locked', flush=True); time.sleep(60)",
                                dir + "/fastrtps_0123456789abcdef_el"});
  ASSERT_TRUE(holder.WaitForOutput("ready", 10s));
  ASSERT_TRUE(locker.WaitForOutput("locked", 10s)) << locker.ErrorOutput();
  std::this_thread::sleep_for(200ms);  // the shell's exec with the redirection

  std::string out, err;
  ASSERT_EQ(testing::RunCommand({CleanStaleShm(), "--dir", dir, "--dry-run"}, &out, &err), 0) << err;
  for (const std::string& name : dead) EXPECT_NE(out.find("stale: " + dir + "/" + name + "\n"), std::string::npos) << out;
  EXPECT_NE(out.find("would remove 5 stale"), std::string::npos) << out;
  EXPECT_NE(out.find("5 in use"), std::string::npos) << out;
  EXPECT_TRUE(fs::exists(dir + "/" + dead[0]));  // a dry run removes nothing

  ASSERT_EQ(testing::RunCommand({CleanStaleShm(), "--dir", dir}, &out, &err), 0) << err;
  EXPECT_NE(out.find("removed 5 stale"), std::string::npos) << out;
  for (const std::string& name : dead) EXPECT_FALSE(fs::exists(dir + "/" + name)) << name;
  for (const auto* group : {&open_group, &locked_group, &unrelated}) {
    for (const std::string& name : *group) EXPECT_TRUE(fs::exists(dir + "/" + name)) << name;
  }

  // Once their processes are gone, the held groups are stale too.
  holder.Signal(SIGKILL);
  locker.Signal(SIGKILL);
  holder.Wait(5s);
  locker.Wait(5s);
  ASSERT_EQ(testing::RunCommand({CleanStaleShm(), "--dir", dir}, &out, &err), 0) << err;
  EXPECT_NE(out.find("removed 5 stale"), std::string::npos) << out;
  for (const std::string& name : unrelated) EXPECT_TRUE(fs::exists(dir + "/" + name)) << name;
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 3);
}

// A real Fast DDS participant: its shared-memory files are in use while it runs, and every one
// of them is stale after SIGKILL. Dry runs only: other tests' participants share /dev/shm.
TEST(CleanStaleShmTest, FilesOfAKilledParticipantAreStale) {
  testing::ChildProcess bridge(
      {testing::BinDir() + "/terrain-pose-bridge", "--domain", std::to_string(testing::TestDomain()), "--stdin"});
  std::set<std::string> files;
  for (int i = 0; i < 300 && files.empty() && bridge.Running(); ++i) {
    std::this_thread::sleep_for(100ms);
    files = MappedShmFiles(bridge.pid());
  }
  ASSERT_FALSE(files.empty()) << "terrain-pose-bridge maps no /dev/shm file (SHM transport off?)";
  std::string out, err;
  ASSERT_EQ(testing::RunCommand({CleanStaleShm(), "--dry-run"}, &out, &err), 0) << err;
  for (const std::string& file : files) EXPECT_EQ(out.find("stale: " + file + "\n"), std::string::npos) << out;

  bridge.Signal(SIGKILL);
  bridge.Wait(5s);
  ASSERT_EQ(testing::RunCommand({CleanStaleShm(), "--dry-run"}, &out, &err), 0) << err;
  for (const std::string& file : files) {
    if (fs::exists(file)) {
      EXPECT_NE(out.find("stale: " + file + "\n"), std::string::npos) << file << "\n" << out;
    }
  }
}

}  // namespace
}  // namespace terrain
