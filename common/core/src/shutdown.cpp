#include "terrain/core/shutdown.h"

#include <atomic>
#include <csignal>
#include <thread>

namespace terrain {
namespace {
std::atomic<bool> g_shutdown{false};
std::atomic<bool> g_installed{false};

extern "C" void HandleShutdownSignal(int) { g_shutdown.store(true); }
}  // namespace

void InstallShutdownHandler() {
  if (g_installed.exchange(true)) return;
  struct sigaction action {};
  action.sa_handler = HandleShutdownSignal;
  sigemptyset(&action.sa_mask);
  action.sa_flags = 0;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

bool ShutdownRequested() { return g_shutdown.load(); }
void RequestShutdown() { g_shutdown.store(true); }

bool WaitForShutdown(std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!g_shutdown.load() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return g_shutdown.load();
}

}  // namespace terrain
