// terrain-grid (restored from a snapshot of a hand-made map) and terrain-planner as separate
// processes; `terrain request` as the client: plans come back over DDS, with the documented
// statuses for bad requests, and a late client still gets a finished result.
// PlannerReplicasTest: two planner replicas share the requests (by hash of request_id) with
// the same plans as one planner; one SIGKILLed mid-plan has its requests taken over and its
// published results re-published, and a restarted replica answers its share again.
#include <gtest/gtest.h>

#include <signal.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "terrain/classes/catalogue.h"
#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/elevation_grid/export.h"
#include "terrain/grid_server/grid_files.h"
#include "terrain/planner_node/planner_node.h"
#include "terrain/testing/planner_samples.h"
#include "terrain/testing/process.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace {

using namespace std::chrono_literals;
namespace fs = std::filesystem;

std::string Bin(const std::string& name) { return testing::BinDir() + "/" + name; }
std::string Domain() { return std::to_string(testing::TestDomain()); }

// A client that joins late: the request ids of the results it received (the transient-local
// results the planners still keep, then the new ones).
class LateClient {
 public:
  explicit LateClient(transport::Participant& participant)
      : reader_(participant, transport::topics::kPlanResult, [this](const msg::plan::PlanResult& r, const transport::SampleMeta&) {
          std::lock_guard<std::mutex> lock(mutex_);
          ids_.insert(r.request_id().to_string());
        }) {}
  std::set<std::string> ids() {
    std::lock_guard<std::mutex> lock(mutex_);
    return ids_;
  }

 private:
  std::mutex mutex_;
  std::set<std::string> ids_;
  transport::Subscriber<msg::plan::PlanResult> reader_;  // last: its callback uses the members above
};

// 6 m x 4.5 m: a lawn between start and goal, pavement around it.
void WriteLawnGridSnapshot(const std::string& dir) {
  fs::remove_all(dir);
  fs::create_directories(dir);
  grid::ElevationGrid g;
  testing::FillLawnGrid(&g);
  grid_server::WriteGridSnapshot(g, dir + "/" + grid_server::kSnapshotFileName);
  grid::ExportRasterDir(g, dir + "/raster");  // the same map for terrain-plan-check
}

class PlannerNodeTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(::testing::TempDir() + "/planner_node_test");
    WriteLawnGridSnapshot(*dir_ + "/grid");
  }
  static void TearDownTestSuite() { delete dir_; }

  void SetUp() override {
    grid_ = std::make_unique<testing::ChildProcess>(std::vector<std::string>{
        Bin("terrain-grid"), "--domain", Domain(), "--snapshot", *dir_ + "/grid"});
    ASSERT_TRUE(grid_->WaitForOutput("terrain-grid ready", 30s)) << grid_->ErrorOutput();
    planner_ = std::make_unique<testing::ChildProcess>(std::vector<std::string>{
        Bin("terrain-planner"), "--domain", Domain()});
    // The planner answers once it holds the map (it waits for the first tiles itself); give
    // the transient-local tiles a moment to arrive in full.
    const auto deadline = std::chrono::steady_clock::now() + 60s;
    while (planner_->ErrorOutput().find("ready") == std::string::npos && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(50ms);
    }
    std::this_thread::sleep_for(1500ms);
  }

  nlohmann::json Request(const std::vector<std::string>& extra, int expected_code) {
    std::vector<std::string> argv = {Bin("terrain"), "request", "--domain", Domain(), "--out", *dir_ + "/plan.json"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    std::string out, err;
    const int code = testing::RunCommand(argv, &out, &err, 240s);
    EXPECT_EQ(code, expected_code) << err << planner_->ErrorOutput();
    std::ifstream in(*dir_ + "/plan.json");
    nlohmann::json j;
    if (in) in >> j;
    return j;
  }

  static std::string* dir_;
  std::unique_ptr<testing::ChildProcess> grid_, planner_;
};
std::string* PlannerNodeTest::dir_ = nullptr;

TEST_F(PlannerNodeTest, PlansComeBackOverDdsWithFullStates) {
  const auto a = Request({"--id", "a1", "--start", "0.5,2.25,0", "--goal", "5.5,2.25,0"}, 0);
  ASSERT_EQ(a["status"], "ok") << a.dump();
  // It planned on the whole map terrain-grid announced: 6 m x 4.5 m of 1.5 cm cells in tiles of
  // 64 x 64 cells = 7 x 5 tiles.
  EXPECT_NE(planner_->ErrorOutput().find("in 35 tiles from"), std::string::npos) << planner_->ErrorOutput();
  EXPECT_NE(planner_->ErrorOutput().find("(all 35 tiles terrain-grid announced)"), std::string::npos);
  EXPECT_GT(a["length_m"].get<double>(), 6.0);             // around the lawn
  EXPECT_LT(a["class_probability"]["grass"].get<double>(), 0.35);
  EXPECT_GT(a["states"].size(), 10u);
  EXPECT_EQ(a["states"][0]["feet"].size(), 6u);
  EXPECT_FALSE(a["transitions"].empty());
  // The JSON of `terrain request` passes the independent plan checker on the same map.
  std::string out, err;
  EXPECT_EQ(testing::RunCommand({Bin("terrain-plan-check"), "--grid", *dir_ + "/grid/raster", "--plan",
                                 *dir_ + "/plan.json"}, &out, &err), 0) << out << err;
  const auto b = Request({"--id", "b1", "--start", "0.5,2.25,0", "--goal", "5.5,2.25,0", "--geometric-only",
                          "--coarse-only"}, 0);
  ASSERT_EQ(b["status"], "ok");
  EXPECT_LT(b["length_m"].get<double>(), a["length_m"].get<double>());  // straight over the lawn
  EXPECT_GT(b["class_probability"]["grass"].get<double>(), 0.5);
  EXPECT_TRUE(!b.contains("states") || b["states"].empty());
}

TEST_F(PlannerNodeTest, BadRequestsGetStatusesAndTheServiceKeepsAnswering) {
  const auto outside = Request({"--id", "bad1", "--start", "0.5,2.25,0", "--goal", "80,2,0"}, 3);
  EXPECT_EQ(outside["status"], "invalid_request");
  EXPECT_EQ(outside["message"], "goal is outside the map");
  const auto nan = Request({"--id", "bad2", "--start", "nan,2.25,0", "--goal", "5,2,0"}, 3);
  EXPECT_EQ(nan["status"], "invalid_request");
  const auto fine = Request({"--id", "ok2", "--start", "0.5,0.3,0", "--goal", "5.5,0.3,0", "--coarse-only"}, 0);
  EXPECT_EQ(fine["status"], "ok");
}

TEST_F(PlannerNodeTest, LateClientStillGetsTheResult) {
  // The same id again: the planner does not plan twice; the transient-local result reaches
  // this new client.
  const auto first = Request({"--id", "late", "--start", "0.5,0.3,0", "--goal", "5.5,0.3,0", "--coarse-only"}, 0);
  ASSERT_EQ(first["status"], "ok");
  const auto again = Request({"--id", "late", "--start", "0.5,0.3,0", "--goal", "5.5,0.3,0", "--coarse-only"}, 0);
  EXPECT_EQ(again["status"], "ok");
  EXPECT_EQ(again["path"], first["path"]);
  EXPECT_NE(planner_->ErrorOutput().find("request late"), std::string::npos);
}

TEST_F(PlannerNodeTest, KeepsOnlyTheNewestResultsForLateClients) {
  // kept_results 2: after four plans a late client gets the newest two; the oldest, sent again,
  // is planned again instead of waiting forever for a result the planner no longer keeps.
  planner_.reset();
  planner_ = std::make_unique<testing::ChildProcess>(
      std::vector<std::string>{Bin("terrain-planner"), "--domain", Domain(), "--kept-results", "2"});
  ASSERT_TRUE(planner_->WaitForErrorOutput("ready", 60s)) << planner_->ErrorOutput();
  std::this_thread::sleep_for(1500ms);
  for (const char* id : {"k1", "k2", "k3", "k4"}) {
    EXPECT_EQ(Request({"--id", id, "--start", "0.5,0.3,0", "--goal", "5.5,0.3,0", "--coarse-only"}, 0)["status"], "ok")
        << id;
  }
  transport::TransportOptions options;
  options.set_domain_id(testing::TestDomain());
  transport::Participant participant(options);
  LateClient late(participant);
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  while (late.ids().size() < 2 && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(100ms);
  std::this_thread::sleep_for(1s);  // anything more would arrive now
  EXPECT_EQ(late.ids(), (std::set<std::string>{"k3", "k4"}));
  const auto again = Request({"--id", "k1", "--start", "0.5,0.3,0", "--goal", "5.5,0.3,0", "--coarse-only"}, 0);
  EXPECT_EQ(again["status"], "ok") << again.dump();
  const std::string log = planner_->ErrorOutput();
  size_t planned = 0;
  for (size_t at = log.find("request k1: ("); at != std::string::npos; at = log.find("request k1: (", at + 1)) ++planned;
  EXPECT_EQ(planned, 2u) << log;  // planned again, not answered from a kept result
}

// --- Replicas ---------------------------------------------------------------------------

TEST(PlannerOwnership, RequestsGoToTheirHashReplicaOrItsLiveSuccessor) {
  for (const std::string id : {"a", "b", "plan-17", "x"}) {
    const int base = static_cast<int>(planner_node::RequestHash(id) % 3);
    EXPECT_EQ(planner_node::OwnerOf(id, {true, true, true}), base) << id;
    std::vector<bool> alive = {true, true, true};
    alive[static_cast<size_t>(base)] = false;
    EXPECT_EQ(planner_node::OwnerOf(id, alive), (base + 1) % 3) << id;
  }
  EXPECT_EQ(planner_node::OwnerOf("a", {}), -1);
  planner::PlannerServiceOptions options;
  options.mutable_replica()->set_index(2);
  options.mutable_replica()->set_count(2);
  EXPECT_THROW(planner_node::ValidateServiceOptions(options), std::invalid_argument);
  options.mutable_replica()->set_index(1);
  options.mutable_replica()->set_heartbeat_period_s(5);
  try {
    planner_node::ValidateServiceOptions(options);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("must be below replica.peer_timeout_s"), std::string::npos) << e.what();
  }
}


class PlannerReplicasTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "/planner_replicas_test";
    WriteLawnGridSnapshot(dir_ + "/grid");
    grid_ = std::make_unique<testing::ChildProcess>(std::vector<std::string>{
        Bin("terrain-grid"), "--domain", Domain(), "--snapshot", dir_ + "/grid"});
    ASSERT_TRUE(grid_->WaitForOutput("terrain-grid ready", 30s)) << grid_->ErrorOutput();
    transport::TransportOptions options;
    options.set_domain_id(testing::TestDomain());
    participant_ = std::make_unique<transport::Participant>(options);
    requests_ = std::make_unique<transport::Publisher<msg::plan::PlanRequest>>(*participant_, transport::topics::kPlanRequest);
    results_ = std::make_unique<transport::Subscriber<msg::plan::PlanResult>>(
        *participant_, transport::topics::kPlanResult,
        [this](const msg::plan::PlanResult& r, const transport::SampleMeta&) {
          std::lock_guard<std::mutex> lock(mutex_);
          received_[r.request_id().to_string()] = r;
        });
  }
  void TearDown() override {
    results_.reset();
    requests_.reset();
    participant_.reset();
  }

  // Starts replica `index` of `count` and waits until it is ready and holds the map.
  std::unique_ptr<testing::ChildProcess> StartPlanner(int index, int count) {
    auto p = std::make_unique<testing::ChildProcess>(std::vector<std::string>{
        Bin("terrain-planner"), "--domain", Domain(), "--replica", std::to_string(index) + "/" + std::to_string(count),
        "--peer-timeout", "1.5"});
    EXPECT_TRUE(p->WaitForErrorOutput("ready (replica", 60s)) << p->ErrorOutput();
    std::this_thread::sleep_for(1500ms);  // the transient-local tiles arrive in full
    return p;
  }

  // Waits (at most 60 s) until `replica` hears replica `peer`: it never declared it dead, or it
  // found it alive again. A replica started long before its peer declares it dead when the
  // start-up grace (--peer-timeout 1.5) ends before the peer's first heartbeat.
  static bool HearsItsPeer(testing::ChildProcess& replica, int peer) {
    const auto hears = [&] {
      const std::string out = replica.ErrorOutput();
      return out.find("replicas dead: " + std::to_string(peer)) == std::string::npos ||
             out.find("replicas alive again") != std::string::npos;
    };
    for (int i = 0; i < 600 && !hears(); ++i) std::this_thread::sleep_for(100ms);
    return hears();
  }

  // A request from (0.5, y) to (5.5, y); full plans go around the lawn.
  void Send(const std::string& id, double y, bool full) {
    msg::plan::PlanRequest r;
    r.header().frame_id("map");
    r.request_id(id);
    r.start().x(0.5);
    r.start().y(y);
    r.goal().x(5.5);
    r.goal().y(y);
    r.options().full_plan(full);
    r.options().gait(msg::plan::GAIT_AUTO);
    requests_->Write(r);
  }

  // Waits until every id has a result; returns them.
  std::map<std::string, msg::plan::PlanResult> WaitForResults(const std::vector<std::string>& ids,
                                                        std::chrono::seconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
      {
        std::lock_guard<std::mutex> lock(mutex_);
        std::map<std::string, msg::plan::PlanResult> out;
        for (const auto& id : ids) {
          const auto it = received_.find(id);
          if (it != received_.end()) out[id] = it->second;
        }
        if (out.size() == ids.size() || std::chrono::steady_clock::now() > deadline) return out;
      }
      std::this_thread::sleep_for(50ms);
    }
  }

  static int Owner(const std::string& id) { return static_cast<int>(planner_node::RequestHash(id) % 2); }

  static void ExpectSamePlan(const msg::plan::PlanResult& a, const msg::plan::PlanResult& b) {
    EXPECT_EQ(a.status(), b.status());
    ASSERT_EQ(a.coarse_path().size(), b.coarse_path().size());
    for (size_t i = 0; i < a.coarse_path().size(); ++i) {
      EXPECT_EQ(a.coarse_path()[i].x(), b.coarse_path()[i].x());
      EXPECT_EQ(a.coarse_path()[i].y(), b.coarse_path()[i].y());
    }
    ASSERT_EQ(a.states().size(), b.states().size());
    for (size_t i = 0; i < a.states().size(); ++i) {
      EXPECT_EQ(a.states()[i].body(), b.states()[i].body()) << "state " << i;
    }
    EXPECT_EQ(a.statistics().length_m(), b.statistics().length_m());
  }

  std::string dir_;
  std::unique_ptr<testing::ChildProcess> grid_;
  std::unique_ptr<transport::Participant> participant_;
  std::unique_ptr<transport::Publisher<msg::plan::PlanRequest>> requests_;
  std::unique_ptr<transport::Subscriber<msg::plan::PlanResult>> results_;
  std::mutex mutex_;
  std::map<std::string, msg::plan::PlanResult> received_;
};

TEST_F(PlannerReplicasTest, TwoReplicasShareTheRequestsWithTheSamePlansAsOne) {
  const std::vector<double> ys = {0.3, 0.45, 2.25, 4.05, 4.2, 0.35, 2.0, 4.1};
  auto one = StartPlanner(0, 1);
  ASSERT_TRUE(requests_->WaitForSubscribers(1, 30s));
  std::vector<std::string> single_ids, pair_ids;
  for (size_t i = 0; i < ys.size(); ++i) {
    single_ids.push_back("one" + std::to_string(i));
    Send(single_ids.back(), ys[i], i % 4 == 0);
  }
  const auto single = WaitForResults(single_ids, 240s);
  ASSERT_EQ(single.size(), ys.size()) << one->ErrorOutput();
  one.reset();  // SIGTERM

  auto p0 = StartPlanner(0, 2);
  auto p1 = StartPlanner(1, 2);
  ASSERT_TRUE(HearsItsPeer(*p0, 1)) << p0->ErrorOutput();
  ASSERT_TRUE(HearsItsPeer(*p1, 0)) << p1->ErrorOutput();
  std::set<int> owners;
  for (size_t i = 0; i < ys.size(); ++i) {
    pair_ids.push_back("two" + std::to_string(i));
    owners.insert(Owner(pair_ids.back()));
    Send(pair_ids.back(), ys[i], i % 4 == 0);
  }
  ASSERT_EQ(owners.size(), 2u) << "the ids must hash to both replicas";
  const auto pair = WaitForResults(pair_ids, 240s);
  ASSERT_EQ(pair.size(), ys.size()) << p0->ErrorOutput() << p1->ErrorOutput();
  std::map<int, int> answered_by;
  for (size_t i = 0; i < ys.size(); ++i) {
    const msg::plan::PlanResult& r = pair.at(pair_ids[i]);
    EXPECT_EQ(r.status(), msg::plan::PLAN_OK) << pair_ids[i] << ": " << r.message();
    EXPECT_EQ(static_cast<int>(r.replica_index()), Owner(pair_ids[i])) << pair_ids[i];
    ++answered_by[r.replica_index()];
    ExpectSamePlan(r, single.at(single_ids[i]));
  }
  EXPECT_EQ(answered_by.size(), 2u) << "P0:\n" << p0->ErrorOutput() << "P1:\n" << p1->ErrorOutput();
  // Every request was planned once: each replica logged only its own.
  for (size_t i = 0; i < ys.size(); ++i) {
    const std::string line = "request " + pair_ids[i] + ": (";
    EXPECT_EQ(p0->ErrorOutput().find(line) != std::string::npos, Owner(pair_ids[i]) == 0) << pair_ids[i];
    EXPECT_EQ(p1->ErrorOutput().find(line) != std::string::npos, Owner(pair_ids[i]) == 1) << pair_ids[i];
  }
}

TEST_F(PlannerReplicasTest, KilledReplicaHasItsRequestsTakenOverAndItsResultsRepublished) {
  auto p0 = StartPlanner(0, 2);
  auto p1 = StartPlanner(1, 2);
  ASSERT_TRUE(HearsItsPeer(*p0, 1)) << p0->ErrorOutput();
  ASSERT_TRUE(requests_->WaitForSubscribers(2, 30s));
  // Batch 1, answered by both before the fault.
  std::vector<std::string> before;
  for (int i = 0; i < 6; ++i) {
    before.push_back("c" + std::to_string(i));
    Send(before.back(), 0.3 + 0.1 * i, false);
  }
  const auto first = WaitForResults(before, 120s);
  ASSERT_EQ(first.size(), before.size()) << p0->ErrorOutput() << p1->ErrorOutput();
  std::set<std::string> answered_by_0;
  for (const auto& [id, r] : first) {
    if (r.replica_index() == 0) answered_by_0.insert(id);
  }
  ASSERT_FALSE(answered_by_0.empty());
  // Batch 2: full plans around the lawn. Replica 0 is frozen (SIGSTOP) as soon as it starts
  // planning its first one, then killed: what it had not published is lost with it.
  std::vector<std::string> during;
  std::string killed_while;
  for (int i = 0; i < 12; ++i) {
    during.push_back("f" + std::to_string(i));
    Send(during.back(), 2.0 + 0.05 * i, true);
    if (killed_while.empty() && Owner(during.back()) == 0) killed_while = during.back();
  }
  ASSERT_FALSE(killed_while.empty());
  ASSERT_TRUE(p0->WaitForErrorOutput("request " + killed_while + ": (", 60s)) << p0->ErrorOutput();
  p0->Signal(SIGSTOP);
  std::this_thread::sleep_for(300ms);  // results already on the wire arrive
  std::set<std::string> unanswered_of_0;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& id : during) {
      if (Owner(id) == 0 && received_.count(id) == 0) unanswered_of_0.insert(id);
    }
  }
  p0->Signal(SIGKILL);
  p0->Wait(10s);
  ASSERT_FALSE(unanswered_of_0.empty()) << "replica 0 answered all its requests before the fault";
  const auto second = WaitForResults(during, 300s);
  ASSERT_EQ(second.size(), during.size()) << p1->ErrorOutput();
  for (const auto& [id, r] : second) {
    EXPECT_EQ(r.status(), msg::plan::PLAN_OK) << id << ": " << r.message();
    if (unanswered_of_0.count(id) != 0) {
      EXPECT_EQ(r.replica_index(), 1u) << id << " was not taken over";
    }
  }
  EXPECT_NE(p1->ErrorOutput().find("replicas dead: 0; taking over"), std::string::npos) << p1->ErrorOutput();
  const std::string taken = *unanswered_of_0.begin();
  std::cout << "replica 0 killed with " << unanswered_of_0.size() << " of its requests unanswered; all "
            << during.size() << " answered, the " << unanswered_of_0.size() << " by replica 1\n";
  // The plan replica 1 made of the killed request equals a fresh plan of the same request.
  Send("again", 2.0 + 0.05 * std::stoi(taken.substr(1)), true);
  const auto again = WaitForResults({"again"}, 240s);
  ASSERT_EQ(again.size(), 1u);
  ExpectSamePlan(again.at("again"), second.at(taken));

  // A late client gets every result, also those the dead replica had published.
  LateClient late(*participant_);
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  std::set<std::string> missing;
  do {
    std::this_thread::sleep_for(100ms);
    const std::set<std::string> late_ids = late.ids();
    missing.clear();
    for (const auto& id : before) if (late_ids.count(id) == 0) missing.insert(id);
    for (const auto& id : during) if (late_ids.count(id) == 0) missing.insert(id);
  } while (!missing.empty() && std::chrono::steady_clock::now() < deadline);
  EXPECT_TRUE(missing.empty()) << "results lost with the dead replica: " << *missing.begin();
  std::cout << "a late client got all " << before.size() + during.size() << " results, "
            << answered_by_0.size() << " of them published by the dead replica before the fault\n";

  // Restarted, replica 0 answers its share of new requests again, once the two replicas have
  // heard each other (replica 1 declared 0 dead; the restarted 0 may have declared 1 dead if its
  // heartbeats came after its start-up grace).
  p0 = StartPlanner(0, 2);
  const auto heard = std::chrono::steady_clock::now();
  ASSERT_TRUE(p1->WaitForErrorOutput("replicas alive again", 60s)) << p1->ErrorOutput();
  ASSERT_TRUE(HearsItsPeer(*p0, 1)) << p0->ErrorOutput();
  std::cout << "restarted replica 0 and replica 1 heard each other "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - heard).count()
            << " s after it was ready\n";
  std::string mine;
  for (int i = 0; mine.empty(); ++i) {
    if (Owner("h" + std::to_string(i)) == 0) mine = "h" + std::to_string(i);
  }
  Send(mine, 2.25, false);
  const auto back = WaitForResults({mine}, 120s);
  ASSERT_EQ(back.size(), 1u) << p0->ErrorOutput();
  EXPECT_EQ(back.at(mine).replica_index(), 0u) << "P0:\n" << p0->ErrorOutput() << "P1:\n" << p1->ErrorOutput();
}

}  // namespace
}  // namespace terrain
