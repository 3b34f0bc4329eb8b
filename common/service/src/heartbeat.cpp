#include "terrain/service/heartbeat.h"

#include <unistd.h>

#include <functional>

#include "terrain/core/hash.h"

namespace terrain {
namespace service {
namespace {

std::string HostName() {
  char buffer[256] = {0};
  if (gethostname(buffer, sizeof(buffer) - 1) != 0) return "unknown";
  return buffer;
}

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

uint64_t InstanceId(const std::string& service_name) {
  const std::string identity = HostName() + "/" + std::to_string(getpid()) + "/" + service_name;
  return Fnv1a64(identity);
}

bool HeartbeatCounter(const terrain::msg::system::Heartbeat& heartbeat, const std::string& name, uint64_t* value) {
  for (const terrain::msg::system::Counter& c : heartbeat.counters()) {
    if (c.name() == name) {
      *value = c.value();
      return true;
    }
  }
  return false;
}

HeartbeatPublisher::HeartbeatPublisher(transport::Bus& bus, std::string service_name,
                                       ServiceStatus& status, std::chrono::milliseconds period)
    : service_name_(std::move(service_name)), status_(status), period_(period),
      publisher_(bus, transport::topics::kHeartbeat),
      instance_id_(InstanceId(service_name_)), thread_([this] { Run(); }) {}

HeartbeatPublisher::~HeartbeatPublisher() {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  status_.SetState(terrain::msg::system::SERVICE_STOPPING);
  PublishNow();
}

void HeartbeatPublisher::PublishNow() {
  terrain::msg::system::Heartbeat heartbeat;
  heartbeat.header().stamp_ns(NowNs());
  heartbeat.header().frame_id("");
  heartbeat.header().sequence_number(sequence_++);
  heartbeat.instance_id(instance_id_);
  heartbeat.service(service_name_);
  heartbeat.host(HostName());
  heartbeat.pid(static_cast<uint32_t>(getpid()));
  status_.FillHeartbeat(&heartbeat);
  try {
    publisher_.Write(heartbeat);
  } catch (const std::exception&) {
    // Best-effort status: a lost heartbeat is not an error of the service.
  }
}

void HeartbeatPublisher::Run() {
  auto next = std::chrono::steady_clock::now();
  while (!stop_.load()) {
    PublishNow();
    next += period_;
    while (!stop_.load() && std::chrono::steady_clock::now() < next) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
}

}  // namespace service
}  // namespace terrain
