// terrain_service: replica liveness from heartbeats and the ring-order succession rule.
#include <gtest/gtest.h>

#include <stdexcept>
#include <thread>

#include "terrain/service/heartbeat.h"
#include "terrain/service/replica_watch.h"
#include "terrain/service/service_status.h"
#include "terrain/testing/process.h"

namespace terrain {
namespace service {
namespace {

using namespace std::chrono_literals;

msg::system::Heartbeat ReplicaHeartbeat(const std::string& service, uint64_t instance, int index, int count,
                                   msg::system::ServiceState state = msg::system::SERVICE_RUNNING) {
  ServiceStatus status;
  status.SetState(state);
  AnnounceReplica(status, index, count);
  msg::system::Heartbeat h;
  status.FillHeartbeat(&h);
  h.service(service);
  h.instance_id(instance);
  return h;
}

TEST(LiveSuccessor, IsTheReplicaItselfOrTheNextLiveOneInRingOrder) {
  EXPECT_EQ(LiveSuccessor(1, {true, true, true}), 1);
  EXPECT_EQ(LiveSuccessor(1, {true, false, true}), 2);
  EXPECT_EQ(LiveSuccessor(2, {true, false, false}), 0);  // wraps around
  EXPECT_EQ(LiveSuccessor(0, {false, false}), -1);
  EXPECT_THROW(LiveSuccessor(3, {true, true}), std::invalid_argument);
  try {
    LiveSuccessor(-1, {true});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "replica -1 is not one of 1 replicas");
  }
  // Every replica's work has exactly one live doer, whatever the set of live replicas.
  for (int mask = 1; mask < 16; ++mask) {
    std::vector<bool> alive(4);
    for (int j = 0; j < 4; ++j) alive[j] = (mask >> j) & 1;
    for (int j = 0; j < 4; ++j) EXPECT_TRUE(alive[LiveSuccessor(j, alive)]) << mask << " " << j;
  }
}

class ReplicaWatchTest : public ::testing::Test {
 protected:
  ReplicaWatchTest() {
    transport::TransportOptions options;
    options.set_domain_id(testing::TestDomain());
    participant_ = std::make_unique<transport::Participant>(options);
  }
  std::unique_ptr<transport::Participant> participant_;
};

TEST_F(ReplicaWatchTest, PeersLiveWhileTheirHeartbeatsComeAndDieWhenSilentOrStopping) {
  ReplicaWatch watch(*participant_, "terrain-x", 1000, 0, 3, 1s);
  const auto t0 = std::chrono::steady_clock::now();
  // Start-up grace: peers never seen count as alive for the first peer timeout.
  EXPECT_EQ(watch.Alive(t0), (std::vector<bool>{true, true, true}));
  EXPECT_EQ(watch.Alive(t0 + 2s), (std::vector<bool>{true, false, false}));
  EXPECT_EQ(ReplicaWatch::DeadList(watch.Alive(t0 + 2s)), "1,2");
  EXPECT_TRUE(watch.PeersKnown(t0 + 2s));  // the start-up grace is over
  watch.OnHeartbeat(ReplicaHeartbeat("terrain-x", 1001, 1, 3), t0 + 2s);
  EXPECT_EQ(watch.Alive(t0 + 2500ms), (std::vector<bool>{true, true, false}));
  EXPECT_EQ(watch.Alive(t0 + 3500ms), (std::vector<bool>{true, false, false}));  // silent
  watch.OnHeartbeat(ReplicaHeartbeat("terrain-x", 1001, 1, 3, msg::system::SERVICE_STOPPING), t0 + 3500ms);
  EXPECT_EQ(watch.Alive(t0 + 3600ms), (std::vector<bool>{true, false, false}));  // stopping
  // Ignored: other services, our own instance, a different replica count, our own index.
  watch.OnHeartbeat(ReplicaHeartbeat("terrain-y", 1002, 2, 3), t0 + 4s);
  watch.OnHeartbeat(ReplicaHeartbeat("terrain-x", 1000, 2, 3), t0 + 4s);
  watch.OnHeartbeat(ReplicaHeartbeat("terrain-x", 1003, 2, 4), t0 + 4s);
  watch.OnHeartbeat(ReplicaHeartbeat("terrain-x", 1004, 0, 3), t0 + 4s);
  EXPECT_EQ(ReplicaWatch::DeadList(watch.Alive(t0 + 4s)), "1,2");
  watch.OnHeartbeat(ReplicaHeartbeat("terrain-x", 1005, 2, 3), t0 + 4s);
  EXPECT_EQ(ReplicaWatch::DeadList(watch.Alive(t0 + 4s)), "1");
}

TEST_F(ReplicaWatchTest, HeartbeatsOverDdsKeepAPeerAlive) {
  ReplicaWatch watch(*participant_, "terrain-z", InstanceId("terrain-z-watch"), 0, 2, 500ms);
  ServiceStatus peer_status;
  AnnounceReplica(peer_status, 1, 2);
  peer_status.SetState(msg::system::SERVICE_RUNNING);
  HeartbeatPublisher peer(*participant_, "terrain-z", peer_status, 100ms);
  std::this_thread::sleep_for(1500ms);  // past the start-up grace: alive only if heard
  EXPECT_EQ(watch.Alive(std::chrono::steady_clock::now()), (std::vector<bool>{true, true}));
}

TEST_F(ReplicaWatchTest, PeersAreKnownOnceAllWereHeardOrTheGraceIsOver) {
  ReplicaWatch watch(*participant_, "terrain-x", 2000, 1, 3, 10s);
  const auto now = std::chrono::steady_clock::now();
  EXPECT_FALSE(watch.PeersKnown(now));
  watch.OnHeartbeat(ReplicaHeartbeat("terrain-x", 2002, 2, 3), now);
  EXPECT_FALSE(watch.PeersKnown(now));  // replica 0 not heard yet
  watch.OnHeartbeat(ReplicaHeartbeat("terrain-x", 2000, 0, 3), now);  // our own heartbeat
  EXPECT_FALSE(watch.PeersKnown(now));
  watch.OnHeartbeat(ReplicaHeartbeat("terrain-x", 2003, 0, 3), now);
  EXPECT_TRUE(watch.PeersKnown(now));
  ReplicaWatch alone(*participant_, "terrain-x", 2000, 0, 1, 10s);
  EXPECT_TRUE(alone.PeersKnown(now));
  ReplicaWatch silent(*participant_, "terrain-x", 2000, 0, 2, 10s);
  EXPECT_TRUE(silent.PeersKnown(std::chrono::steady_clock::now() + 11s));
}

TEST_F(ReplicaWatchTest, BadArgumentsAreRefused) {
  try {
    ReplicaWatch watch(*participant_, "terrain-x", 1, 2, 2, 1s);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "replica index 2 of 2 replicas is invalid (need 0 <= index < count)");
  }
  EXPECT_THROW(ReplicaWatch(*participant_, "terrain-x", 1, 0, 2, 0s), std::invalid_argument);
}

}  // namespace
}  // namespace service
}  // namespace terrain
