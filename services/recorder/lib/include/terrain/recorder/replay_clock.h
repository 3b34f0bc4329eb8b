#pragma once
// Paces replayed messages: message i is due at start + (log_time_i - first_log_time) / rate,
// shifted by the time spent paused. Thread-safe pause / resume.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <mutex>

namespace terrain {
namespace recorder {

class ReplayClock {
 public:
  using Clock = std::chrono::steady_clock;
  // `rate` > 0 (1 = recorded speed); `max_rate`: no waiting at all.
  ReplayClock(double rate, bool max_rate);

  // Anchors the clock: `first_log_time` [ns] is due now.
  void Start(uint64_t first_log_time);
  // Blocks until `log_time` [ns] is due (and not paused). Returns false when `stop()` became
  // true while waiting. `intended` receives the due time.
  bool WaitUntilDue(uint64_t log_time, const std::function<bool()>& stop, Clock::time_point* intended);

  void SetPaused(bool paused);
  void TogglePause() { SetPaused(!paused()); }
  bool paused() const { return paused_.load(); }
  double rate() const { return rate_; }

 private:
  double rate_;
  bool max_rate_;
  uint64_t first_log_time_ = 0;
  Clock::time_point start_;
  std::mutex mutex_;
  Clock::duration paused_total_{0};
  Clock::time_point paused_since_;
  std::atomic<bool> paused_{false};
};

}  // namespace recorder
}  // namespace terrain
