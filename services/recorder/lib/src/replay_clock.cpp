#include "terrain/recorder/replay_clock.h"

#include <stdexcept>
#include <thread>

namespace terrain {
namespace recorder {

ReplayClock::ReplayClock(double rate, bool max_rate) : rate_(rate), max_rate_(max_rate) {
  if (!(rate > 0)) throw std::invalid_argument("replay rate must be positive");
}

void ReplayClock::Start(uint64_t first_log_time) {
  std::lock_guard<std::mutex> lock(mutex_);
  first_log_time_ = first_log_time;
  start_ = Clock::now();
  paused_total_ = Clock::duration(0);
  if (paused_.load()) paused_since_ = start_;
}

void ReplayClock::SetPaused(bool paused) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (paused == paused_.load()) return;
  if (paused) {
    paused_since_ = Clock::now();
  } else {
    paused_total_ += Clock::now() - paused_since_;
  }
  paused_.store(paused);
}

bool ReplayClock::WaitUntilDue(uint64_t log_time, const std::function<bool()>& stop,
                               Clock::time_point* intended) {
  while (true) {
    if (stop()) return false;
    Clock::time_point due;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      const double offset_ns =
          log_time >= first_log_time_ ? static_cast<double>(log_time - first_log_time_) / rate_ : 0.0;
      due = start_ + paused_total_ +
            std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::nano>(offset_ns));
    }
    if (paused_.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      continue;
    }
    if (intended != nullptr) *intended = due;
    if (max_rate_) return true;
    const auto now = Clock::now();
    if (now >= due) return true;
    // Sleep in slices so stop and pause are seen within 20 ms; spin the last 200 us.
    const auto left = due - now;
    if (left > std::chrono::milliseconds(20)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    } else if (left > std::chrono::microseconds(200)) {
      std::this_thread::sleep_for(left - std::chrono::microseconds(150));
    } else {
      std::this_thread::yield();
    }
  }
}

}  // namespace recorder
}  // namespace terrain
