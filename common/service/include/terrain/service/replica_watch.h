#pragma once
// Liveness of the N replicas of one service, from their heartbeats, and the ring-order rule
// by which a live replica succeeds a dead one. Used by the classifier (shards) and the
// planner (requests); every replica computes the same owner from the same set of live peers.
//
// A replica announces itself with the heartbeat counters replica_index and replica_count
// (Announce). A peer is dead when its heartbeat has not been seen for peer_timeout, when its
// last heartbeat said STOPPING, or when it was never seen within peer_timeout of our start
// (start-up grace: replicas that start together do not take each other's work).
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include <terrain_idl/terrain_system.h>

#include "terrain/service/service_status.h"
#include "terrain/transport/bus.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace service {

// The replica that does the work of replica `j`: j itself when alive, else the first live
// replica after it in ring order (j + 1, j + 2, ... mod N). -1 when none lives.
// Throws std::invalid_argument unless 0 <= j < alive.size().
int LiveSuccessor(int j, const std::vector<bool>& alive);

// Sets the heartbeat counters replica_index / replica_count that peers watch.
void AnnounceReplica(ServiceStatus& status, int index, int count);

class ReplicaWatch {
 public:
  // Watches terrain/heartbeat for `service_name` replicas other than `own_instance_id`.
  // Throws std::invalid_argument unless 0 <= index < count and peer_timeout > 0.
  ReplicaWatch(transport::Bus& bus, std::string service_name, uint64_t own_instance_id,
               int index, int count, std::chrono::duration<double> peer_timeout);
  ~ReplicaWatch();
  ReplicaWatch(const ReplicaWatch&) = delete;
  ReplicaWatch& operator=(const ReplicaWatch&) = delete;

  // alive[j] for every replica j at time `now` (alive[index] is always true).
  std::vector<bool> Alive(std::chrono::steady_clock::time_point now) const;
  // True once every peer has been seen at least once or the start-up grace (peer_timeout since
  // our start) is over: from then on Alive() reports what the heartbeats say, not the grace.
  bool PeersKnown(std::chrono::steady_clock::time_point now) const;
  // Comma-separated indices of the dead replicas in `alive`, or "none".
  static std::string DeadList(const std::vector<bool>& alive);

  int index() const { return index_; }
  int count() const { return count_; }

  // Feeds one heartbeat (the subscription calls this; public for tests).
  void OnHeartbeat(const msg::system::Heartbeat& heartbeat, std::chrono::steady_clock::time_point now);

 private:
  struct Peer {
    std::chrono::steady_clock::time_point last_seen;
    bool stopping = false;
  };
  std::string service_name_;
  uint64_t own_instance_id_;
  int index_, count_;
  std::chrono::duration<double> peer_timeout_;
  std::chrono::steady_clock::time_point start_;
  mutable std::mutex mutex_;
  std::map<int, Peer> peers_;  // by replica index
  std::set<uint64_t> warned_;  // instances already warned about (once each)
  std::unique_ptr<transport::Subscriber<msg::system::Heartbeat>> heartbeats_;
};

}  // namespace service
}  // namespace terrain
