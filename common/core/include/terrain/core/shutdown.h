#pragma once
// Clean shutdown on SIGINT / SIGTERM: services install the handler once at start, poll
// ShutdownRequested() or block in WaitForShutdown(), then stop their DDS entities in order.
#include <chrono>

namespace terrain {

// Installs SIGINT and SIGTERM handlers (idempotent). The handler only sets a flag.
void InstallShutdownHandler();
bool ShutdownRequested();
// Requests shutdown from code (as the signal would).
void RequestShutdown();
// Blocks until shutdown is requested or `timeout` passes; returns ShutdownRequested().
bool WaitForShutdown(std::chrono::milliseconds timeout);

}  // namespace terrain
