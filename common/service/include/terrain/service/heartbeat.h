#pragma once
// Publishes a Heartbeat sample for one service instance at a fixed period on its own thread.
#include <atomic>
#include <chrono>
#include <memory>
#include <string>
#include <thread>

#include "terrain/service/service_status.h"
#include "terrain/transport/bus.h"
#include "terrain/transport/publisher.h"

namespace terrain {
namespace service {

// Instance id: a hash of host, pid and service name (stable for the life of the process).
uint64_t InstanceId(const std::string& service_name);

// The value of counter `name` in `heartbeat` into *value; false when it has no such counter.
bool HeartbeatCounter(const terrain::msg::system::Heartbeat& heartbeat, const std::string& name, uint64_t* value);

class HeartbeatPublisher {
 public:
  HeartbeatPublisher(transport::Bus& bus, std::string service_name,
                     ServiceStatus& status, std::chrono::milliseconds period);
  ~HeartbeatPublisher();  // publishes a final STOPPING sample
  HeartbeatPublisher(const HeartbeatPublisher&) = delete;
  HeartbeatPublisher& operator=(const HeartbeatPublisher&) = delete;

  void PublishNow();

 private:
  void Run();
  std::string service_name_;
  ServiceStatus& status_;
  std::chrono::milliseconds period_;
  transport::Publisher<terrain::msg::system::Heartbeat> publisher_;
  uint64_t instance_id_;
  uint64_t sequence_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace service
}  // namespace terrain
