#pragma once
// What a service reports about itself in its heartbeat: state, work rate, queue depth,
// last error and named counters. Thread-safe; nodes update it from any thread.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>

#include <terrain_idl/terrain_system.h>

namespace terrain {
namespace service {

// "starting", "running", "degraded", "stopping", "failed" ("unknown" for another value).
const char* ServiceStateName(terrain::msg::system::ServiceState state);

class ServiceStatus {
 public:
  ServiceStatus();

  void SetState(terrain::msg::system::ServiceState state);
  terrain::msg::system::ServiceState state() const { return state_.load(); }
  // Records an error: last_error is set and the state becomes DEGRADED while RUNNING.
  void ReportError(const std::string& message);
  // One unit of the service's main work done (a frame integrated, a batch classified...).
  void CountWork(uint64_t items = 1);
  void SetQueueDepth(uint32_t depth) { queue_depth_.store(depth); }
  // Adds `delta` to a named counter (e.g. "frames_rejected").
  void Add(const std::string& counter, uint64_t delta = 1);
  // Sets a named counter to `value` (gauges: replica index, shards owned, regions held...).
  void Set(const std::string& counter, uint64_t value);
  uint64_t Get(const std::string& counter) const;

  // Fills the heartbeat fields and resets the rate window.
  void FillHeartbeat(terrain::msg::system::Heartbeat* heartbeat);

 private:
  std::atomic<terrain::msg::system::ServiceState> state_;
  std::atomic<uint64_t> work_total_{0};
  std::atomic<uint32_t> queue_depth_{0};
  mutable std::mutex mutex_;
  std::string last_error_;
  std::map<std::string, uint64_t> counters_;
  uint64_t work_at_last_fill_ = 0;
  std::chrono::steady_clock::time_point last_fill_;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace service
}  // namespace terrain
