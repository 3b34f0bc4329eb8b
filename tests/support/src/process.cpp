#include "terrain/testing/process.h"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <csignal>

extern char** environ;

namespace terrain {
namespace testing {

ChildProcess::ChildProcess(std::vector<std::string> argv, std::map<std::string, std::string> extra_env) {
  int in_pipe[2], out_pipe[2], err_pipe[2];
  // Close-on-exec: otherwise every later child inherits this child's stdin write end, and
  // CloseStdin() gives it no EOF while a sibling started after it still runs.
  if (pipe2(in_pipe, O_CLOEXEC) != 0 || pipe2(out_pipe, O_CLOEXEC) != 0 || pipe2(err_pipe, O_CLOEXEC) != 0) {
    throw std::runtime_error("pipe failed");
  }
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string entry = *e;
    const auto eq = entry.find('=');
    if (eq != std::string::npos && extra_env.count(entry.substr(0, eq))) continue;
    env_strings.push_back(entry);
  }
  for (const auto& [k, v] : extra_env) env_strings.push_back(k + "=" + v);
  std::vector<char*> env_ptrs;
  for (auto& s : env_strings) env_ptrs.push_back(s.data());
  env_ptrs.push_back(nullptr);
  std::vector<char*> arg_ptrs;
  for (auto& a : argv) arg_ptrs.push_back(a.data());
  arg_ptrs.push_back(nullptr);

  pid_ = fork();
  if (pid_ < 0) throw std::runtime_error(std::string("fork failed: ") + std::strerror(errno));
  if (pid_ == 0) {
    dup2(in_pipe[0], 0);
    dup2(out_pipe[1], 1);
    dup2(err_pipe[1], 2);
    for (int fd : {in_pipe[0], in_pipe[1], out_pipe[0], out_pipe[1], err_pipe[0], err_pipe[1]}) close(fd);
    execve(arg_ptrs[0], arg_ptrs.data(), env_ptrs.data());
    std::fprintf(stderr, "exec %s failed: %s\n", arg_ptrs[0], std::strerror(errno));
    _exit(127);
  }
  close(in_pipe[0]);
  close(out_pipe[1]);
  close(err_pipe[1]);
  stdin_fd_ = in_pipe[1];
  stdout_fd_ = out_pipe[0];
  stderr_fd_ = err_pipe[0];
  fcntl(stdout_fd_, F_SETFL, O_NONBLOCK);
  fcntl(stderr_fd_, F_SETFL, O_NONBLOCK);
}

ChildProcess::~ChildProcess() {
  if (Running()) {
    Signal(SIGTERM);
    if (Wait(std::chrono::seconds(3)) < 0) {
      Signal(SIGKILL);
      Wait(std::chrono::seconds(3));
    }
  }
  for (int fd : {stdin_fd_, stdout_fd_, stderr_fd_}) {
    if (fd >= 0) close(fd);
  }
}

void ChildProcess::Drain() {
  char buffer[65536];
  for (auto [fd, dest] : {std::pair<int, std::string*>{stdout_fd_, &out_}, {stderr_fd_, &err_}}) {
    if (fd < 0) continue;
    for (;;) {
      const ssize_t n = read(fd, buffer, sizeof(buffer));
      if (n <= 0) break;
      dest->append(buffer, static_cast<size_t>(n));
    }
  }
}

bool ChildProcess::Running() {
  if (exited_) return false;
  int status = 0;
  const pid_t r = waitpid(pid_, &status, WNOHANG);
  if (r == pid_) {
    exited_ = true;
    exit_code_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    Drain();
    return false;
  }
  return true;
}

int ChildProcess::Wait(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (Running()) {
    Drain();
    if (std::chrono::steady_clock::now() >= deadline) return -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  Drain();
  return exit_code_;
}

void ChildProcess::Signal(int signal_number) {
  if (!exited_) kill(pid_, signal_number);
}

std::string ChildProcess::Output() {
  Drain();
  return out_;
}

std::string ChildProcess::ErrorOutput() {
  Drain();
  return err_;
}

bool ChildProcess::WaitFor(const std::string& stream, const std::string& text, std::chrono::milliseconds timeout) {
  const std::string& captured = stream == "stdout" ? out_ : err_;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    Drain();
    if (captured.find(text) != std::string::npos) return true;
    if (!Running() || std::chrono::steady_clock::now() >= deadline) {
      Drain();
      return captured.find(text) != std::string::npos;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

bool ChildProcess::WaitForOutput(const std::string& text, std::chrono::milliseconds timeout) {
  return WaitFor("stdout", text, timeout);
}

bool ChildProcess::WaitForErrorOutput(const std::string& text, std::chrono::milliseconds timeout) {
  return WaitFor("stderr", text, timeout);
}

bool ChildProcess::WriteStdin(const std::string& text) {
  if (stdin_fd_ < 0) return false;
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = write(stdin_fd_, text.data() + done, text.size() - done);
    if (n <= 0) return false;
    done += static_cast<size_t>(n);
  }
  return true;
}

void ChildProcess::CloseStdin() {
  if (stdin_fd_ >= 0) {
    close(stdin_fd_);
    stdin_fd_ = -1;
  }
}

int RunCommand(const std::vector<std::string>& argv, std::string* out, std::string* err,
               std::chrono::milliseconds timeout) {
  ChildProcess child(argv);
  child.CloseStdin();
  const int code = child.Wait(timeout);
  if (out != nullptr) *out = child.Output();
  if (err != nullptr) *err = child.ErrorOutput();
  return code;
}

double ProcessCpuSeconds(int pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  const std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t close = stat.rfind(')');  // the command name may contain spaces and parentheses
  if (close == std::string::npos) return 0;
  std::istringstream fields(stat.substr(close + 2));
  std::string field;
  unsigned long long ticks = 0;
  for (int i = 3; i <= 15 && fields >> field; ++i) {  // field 3 is the state
    if (i == 14 || i == 15) ticks += std::stoull(field);  // utime, stime [clock ticks]
  }
  return static_cast<double>(ticks) / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

int TestDomain() {
  const char* env = std::getenv("TERRAIN_DDS_DOMAIN");
  return env != nullptr ? std::atoi(env) : 42;
}

std::string BinDir() {
  const char* env = std::getenv("TERRAIN_BIN_DIR");
  return env != nullptr ? env : "build/bin";
}

std::string SourceDir() {
  const char* env = std::getenv("TERRAIN_SOURCE_DIR");
  return env != nullptr ? env : ".";
}

}  // namespace testing
}  // namespace terrain
