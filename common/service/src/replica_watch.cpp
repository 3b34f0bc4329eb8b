#include "terrain/service/replica_watch.h"

#include <stdexcept>

#include "terrain/core/logging.h"
#include "terrain/service/heartbeat.h"

namespace terrain {
namespace service {
int LiveSuccessor(int j, const std::vector<bool>& alive) {
  const int count = static_cast<int>(alive.size());
  if (j < 0 || j >= count) {
    throw std::invalid_argument("replica " + std::to_string(j) + " is not one of " + std::to_string(count) +
                                " replicas");
  }
  for (int step = 0; step < count; ++step) {
    const int k = (j + step) % count;
    if (alive[static_cast<size_t>(k)]) return k;
  }
  return -1;
}

void AnnounceReplica(ServiceStatus& status, int index, int count) {
  status.Set("replica_index", static_cast<uint64_t>(index));
  status.Set("replica_count", static_cast<uint64_t>(count));
}

ReplicaWatch::ReplicaWatch(transport::Bus& bus, std::string service_name,
                           uint64_t own_instance_id, int index, int count,
                           std::chrono::duration<double> peer_timeout)
    : service_name_(std::move(service_name)), own_instance_id_(own_instance_id), index_(index), count_(count),
      peer_timeout_(peer_timeout), start_(std::chrono::steady_clock::now()) {
  if (count < 1 || index < 0 || index >= count) {
    throw std::invalid_argument("replica index " + std::to_string(index) + " of " + std::to_string(count) +
                                " replicas is invalid (need 0 <= index < count)");
  }
  if (!(peer_timeout.count() > 0)) {
    throw std::invalid_argument("replica peer timeout must be > 0 s, got " + std::to_string(peer_timeout.count()));
  }
  if (count > 1) {
    heartbeats_ = std::make_unique<transport::Subscriber<msg::system::Heartbeat>>(
        bus, transport::topics::kHeartbeat, [this](const msg::system::Heartbeat& h, const transport::SampleMeta&) {
          OnHeartbeat(h, std::chrono::steady_clock::now());
        });
  }
}

ReplicaWatch::~ReplicaWatch() { heartbeats_.reset(); }

void ReplicaWatch::OnHeartbeat(const msg::system::Heartbeat& h, std::chrono::steady_clock::time_point now) {
  if (h.service() != service_name_ || h.instance_id() == own_instance_id_) return;
  uint64_t index = 0, count = 0;
  if (!HeartbeatCounter(h, "replica_index", &index) || !HeartbeatCounter(h, "replica_count", &count)) return;
  std::lock_guard<std::mutex> lock(mutex_);
  const bool first_warning = warned_.count(h.instance_id()) == 0;
  if (count != static_cast<uint64_t>(count_)) {
    if (!first_warning) return;
    warned_.insert(h.instance_id());
    log::Warn(service_name_) << "ignoring replica " << index << " of " << count << " (pid " << h.pid()
                             << "): this replica counts " << count_ << " replicas";
    return;
  }
  if (index == static_cast<uint64_t>(index_)) {
    if (!first_warning) return;
    warned_.insert(h.instance_id());
    log::Warn(service_name_) << "another replica with index " << index << " is running (pid " << h.pid() << ")";
    return;
  }
  if (index >= static_cast<uint64_t>(count_)) return;
  Peer& p = peers_[static_cast<int>(index)];
  p.last_seen = now;
  p.stopping = h.state() == msg::system::SERVICE_STOPPING;
}

std::vector<bool> ReplicaWatch::Alive(std::chrono::steady_clock::time_point now) const {
  std::vector<bool> alive(static_cast<size_t>(count_), true);
  std::lock_guard<std::mutex> lock(mutex_);
  for (int j = 0; j < count_; ++j) {
    if (j == index_) continue;
    const auto it = peers_.find(j);
    if (it == peers_.end()) {
      alive[static_cast<size_t>(j)] = now - start_ < peer_timeout_;  // never seen: start-up grace
    } else {
      alive[static_cast<size_t>(j)] = !it->second.stopping && now - it->second.last_seen < peer_timeout_;
    }
  }
  return alive;
}

bool ReplicaWatch::PeersKnown(std::chrono::steady_clock::time_point now) const {
  if (now - start_ >= peer_timeout_) return true;
  std::lock_guard<std::mutex> lock(mutex_);
  for (int j = 0; j < count_; ++j) {
    if (j != index_ && peers_.count(j) == 0) return false;
  }
  return true;
}

std::string ReplicaWatch::DeadList(const std::vector<bool>& alive) {
  std::string dead;
  for (size_t j = 0; j < alive.size(); ++j) {
    if (!alive[j]) dead += (dead.empty() ? "" : ",") + std::to_string(j);
  }
  return dead.empty() ? "none" : dead;
}

}  // namespace service
}  // namespace terrain
