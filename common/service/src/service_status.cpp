#include "terrain/service/service_status.h"

namespace terrain {
namespace service {

ServiceStatus::ServiceStatus()
    : state_(terrain::msg::system::SERVICE_STARTING),
      last_fill_(std::chrono::steady_clock::now()),
      start_(last_fill_) {}

const char* ServiceStateName(terrain::msg::system::ServiceState state) {
  switch (state) {
    case terrain::msg::system::SERVICE_STARTING: return "starting";
    case terrain::msg::system::SERVICE_RUNNING: return "running";
    case terrain::msg::system::SERVICE_DEGRADED: return "degraded";
    case terrain::msg::system::SERVICE_STOPPING: return "stopping";
    case terrain::msg::system::SERVICE_FAILED: return "failed";
  }
  return "unknown";
}

void ServiceStatus::SetState(terrain::msg::system::ServiceState state) { state_.store(state); }

void ServiceStatus::ReportError(const std::string& message) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    last_error_ = message;
    ++counters_["errors"];
  }
  auto expected = terrain::msg::system::SERVICE_RUNNING;
  state_.compare_exchange_strong(expected, terrain::msg::system::SERVICE_DEGRADED);
}

void ServiceStatus::CountWork(uint64_t items) { work_total_.fetch_add(items); }

void ServiceStatus::Add(const std::string& counter, uint64_t delta) {
  std::lock_guard<std::mutex> lock(mutex_);
  counters_[counter] += delta;
}

void ServiceStatus::Set(const std::string& counter, uint64_t value) {
  std::lock_guard<std::mutex> lock(mutex_);
  counters_[counter] = value;
}

uint64_t ServiceStatus::Get(const std::string& counter) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = counters_.find(counter);
  return it == counters_.end() ? 0 : it->second;
}

void ServiceStatus::FillHeartbeat(terrain::msg::system::Heartbeat* heartbeat) {
  const auto now = std::chrono::steady_clock::now();
  std::lock_guard<std::mutex> lock(mutex_);
  const uint64_t work = work_total_.load();
  const double seconds = std::chrono::duration<double>(now - last_fill_).count();
  heartbeat->state(state_.load());
  heartbeat->rate_hz(seconds > 0 ? static_cast<double>(work - work_at_last_fill_) / seconds : 0.0);
  heartbeat->queue_depth(queue_depth_.load());
  heartbeat->last_error(last_error_);
  heartbeat->uptime_s(std::chrono::duration<double>(now - start_).count());
  heartbeat->counters().clear();
  terrain::msg::system::Counter total;
  total.name("work_total");
  total.value(work);
  heartbeat->counters().push_back(total);
  for (const auto& [name, value] : counters_) {
    terrain::msg::system::Counter c;
    c.name(name);
    c.value(value);
    heartbeat->counters().push_back(c);
  }
  work_at_last_fill_ = work;
  last_fill_ = now;
}

}  // namespace service
}  // namespace terrain
