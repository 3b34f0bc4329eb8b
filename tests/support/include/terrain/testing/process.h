#pragma once
// Starts a second process for multi-process tests (a real DDS peer, a service executable),
// captures its output, and makes sure it is gone when the test ends.
#include <chrono>
#include <map>
#include <string>
#include <vector>

namespace terrain {
namespace testing {

class ChildProcess {
 public:
  // argv[0] is the executable path. `extra_env` is added to the current environment.
  ChildProcess(std::vector<std::string> argv, std::map<std::string, std::string> extra_env = {});
  ~ChildProcess();  // SIGTERM, then SIGKILL after 3 s
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  int pid() const { return pid_; }
  bool Running();
  // Waits for exit; returns the exit code (128+signal if killed), or -1 on timeout.
  int Wait(std::chrono::milliseconds timeout);
  void Signal(int signal_number);
  // Everything the child wrote to stdout / stderr so far.
  std::string Output();
  std::string ErrorOutput();
  // Waits until stdout contains `text`; false on timeout or exit.
  bool WaitForOutput(const std::string& text, std::chrono::milliseconds timeout);
  // The same for stderr (where the services log).
  bool WaitForErrorOutput(const std::string& text, std::chrono::milliseconds timeout);
  // Writes to the child's stdin (false if it is closed or the child is gone).
  bool WriteStdin(const std::string& text);
  // Closes the child's stdin (peers use EOF on stdin as "stop").
  void CloseStdin();

 private:
  void Drain();
  bool WaitFor(const std::string& stream, const std::string& text, std::chrono::milliseconds timeout);
  int pid_ = -1;
  int stdin_fd_ = -1;
  int stdout_fd_ = -1;
  int stderr_fd_ = -1;
  bool exited_ = false;
  int exit_code_ = -1;
  std::string out_;
  std::string err_;
};

// Runs a command to completion; returns the exit code and fills stdout / stderr.
int RunCommand(const std::vector<std::string>& argv, std::string* out, std::string* err,
               std::chrono::milliseconds timeout = std::chrono::seconds(120));

// CPU time a process has used so far: utime + stime from /proc/PID/stat [s]; 0 when unreadable
// (the process is gone). Benchmarks report the CPU of the processes they start with it.
double ProcessCpuSeconds(int pid);

// DDS domain of this test (TERRAIN_DDS_DOMAIN, set per test binary by CMake), default 42.
int TestDomain();
// Paths of the build (TERRAIN_BIN_DIR) and source tree (TERRAIN_SOURCE_DIR).
std::string BinDir();
std::string SourceDir();

}  // namespace testing
}  // namespace terrain
