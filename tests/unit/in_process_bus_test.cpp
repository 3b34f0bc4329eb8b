// transport::InProcessBus: delivery through the generated type support, durability and history
// from the profiles file (transient-local late joiners, keep-last per key, Unregister), readers
// without a callback, WaitUntilIdle over callback chains, and the errors it must raise.
#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <string>
#include <vector>

#include "terrain/transport/errors.h"
#include "terrain/transport/in_process_bus.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"
#include "terrain/transport/topics.h"

namespace terrain {
namespace transport {
namespace {

using namespace std::chrono_literals;

msg::blocks::BlockLabelBatch Labels(int region_x, uint64_t version) {
  msg::blocks::BlockLabelBatch batch;
  batch.region().x(region_x);
  batch.map_version(version);
  batch.catalogue("outdoor");
  msg::blocks::BlockLabel label;
  label.key().x(region_x * 8);
  label.label(3);
  label.probabilities({0.1f, 0.2f, 0.7f});
  batch.labels().push_back(label);
  return batch;
}

// Collects what a callback reader receives.
template <typename T>
struct Received {
  std::mutex mutex;
  std::vector<T> samples;
  std::vector<SampleMeta> metas;
  typename Subscriber<T>::Callback Callback() {
    return [this](const T& sample, const SampleMeta& meta) {
      std::lock_guard<std::mutex> lock(mutex);
      samples.push_back(sample);
      metas.push_back(meta);
    };
  }
};

TEST(InProcessBusTest, DeliversAnEqualCopyThroughTheTypeSupport) {
  InProcessBus bus;
  Received<msg::blocks::BlockLabelBatch> received;
  Subscriber<msg::blocks::BlockLabelBatch> reader(bus, topics::kBlockLabels, received.Callback());
  Publisher<msg::blocks::BlockLabelBatch> writer(bus, topics::kBlockLabels);
  EXPECT_EQ(writer.MatchedSubscribers(), 1u);
  EXPECT_EQ(reader.MatchedPublishers(), 1u);
  const msg::blocks::BlockLabelBatch sent = Labels(2, 7);
  writer.Write(sent);
  ASSERT_TRUE(bus.WaitUntilIdle());
  ASSERT_EQ(received.samples.size(), 1u);
  EXPECT_EQ(received.samples[0], sent);
  EXPECT_GT(received.metas[0].source_timestamp_ns, 0);
  EXPECT_GE(received.metas[0].reception_timestamp_ns, received.metas[0].source_timestamp_ns);
  EXPECT_FALSE(received.metas[0].writer_guid.empty());
  EXPECT_EQ(bus.samples_written(), 1u);
  EXPECT_EQ(bus.samples_delivered(), 1u);
}

TEST(InProcessBusTest, TransientLocalLateJoinerGetsTheLatestSampleOfEveryKey) {
  InProcessBus bus;
  const Topic<msg::blocks::BlockLabelBatch> map_state{topics::kBlockLabels.name, "map_state"};
  Publisher<msg::blocks::BlockLabelBatch> writer(bus, map_state);
  writer.Write(Labels(1, 1));
  writer.Write(Labels(2, 1));
  writer.Write(Labels(1, 2));  // replaces region 1's version 1 (KEEP_LAST 1 per key)
  Received<msg::blocks::BlockLabelBatch> late;
  Subscriber<msg::blocks::BlockLabelBatch> reader(bus, map_state, late.Callback());
  ASSERT_TRUE(bus.WaitUntilIdle());
  ASSERT_EQ(late.samples.size(), 2u);
  EXPECT_EQ(late.samples[0].region().x(), 2);  // write order of what is retained
  EXPECT_EQ(late.samples[0].map_version(), 1u);
  EXPECT_EQ(late.samples[1].region().x(), 1);
  EXPECT_EQ(late.samples[1].map_version(), 2u);
}

// terrain/block_labels' profile map_state_frequent keeps four samples per key in the writer
// (deploy/dds/profiles.xml): a late joiner gets them oldest first, the newest last.
TEST(InProcessBusTest, LabelsLateJoinerGetsUpToFourSamplesPerKeyOldestFirst) {
  InProcessBus bus;
  Publisher<msg::blocks::BlockLabelBatch> writer(bus, topics::kBlockLabels);
  for (uint64_t v = 1; v <= 6; ++v) writer.Write(Labels(1, v));
  Received<msg::blocks::BlockLabelBatch> late;
  Subscriber<msg::blocks::BlockLabelBatch> reader(bus, topics::kBlockLabels, late.Callback());
  ASSERT_TRUE(bus.WaitUntilIdle());
  ASSERT_EQ(late.samples.size(), 4u);
  for (size_t i = 0; i < 4; ++i) EXPECT_EQ(late.samples[i].map_version(), 3u + i);
}

TEST(InProcessBusTest, VolatileLateJoinerGetsNothingOld) {
  InProcessBus bus;
  Publisher<msg::plan::PlanCancel> writer(bus, topics::kPlanCancel);  // request_reply: volatile
  msg::plan::PlanCancel cancel;
  cancel.request_id("a");
  writer.Write(cancel);
  Received<msg::plan::PlanCancel> late;
  Subscriber<msg::plan::PlanCancel> reader(bus, topics::kPlanCancel, late.Callback());
  ASSERT_TRUE(bus.WaitUntilIdle());
  EXPECT_TRUE(late.samples.empty());
  cancel.request_id("b");
  writer.Write(cancel);
  ASSERT_TRUE(bus.WaitUntilIdle());
  ASSERT_EQ(late.samples.size(), 1u);
  EXPECT_EQ(late.samples[0].request_id(), "b");
}

TEST(InProcessBusTest, UnregisteredKeysAreNotReplayed) {
  InProcessBus bus;
  Publisher<msg::blocks::BlockLabelBatch> writer(bus, topics::kBlockLabels);
  writer.Write(Labels(1, 1));
  writer.Write(Labels(2, 1));
  writer.Unregister(Labels(1, 0));  // only the key matters
  Received<msg::blocks::BlockLabelBatch> late;
  Subscriber<msg::blocks::BlockLabelBatch> reader(bus, topics::kBlockLabels, late.Callback());
  ASSERT_TRUE(bus.WaitUntilIdle());
  ASSERT_EQ(late.samples.size(), 1u);
  EXPECT_EQ(late.samples[0].region().x(), 2);
  try {
    writer.Unregister(Labels(9, 0));
    FAIL() << "unregistering a key never written must throw";
  } catch (const TransportError& e) {
    EXPECT_NE(std::string(e.what()).find("never wrote that key"), std::string::npos) << e.what();
  }
}

TEST(InProcessBusTest, ReaderWithoutCallbackKeepsTheLastDepthSamples) {
  InProcessBus bus;
  Subscriber<msg::system::Heartbeat> reader(bus, topics::kHeartbeat);  // status: KEEP_LAST 8
  Publisher<msg::system::Heartbeat> writer(bus, topics::kHeartbeat);
  EXPECT_FALSE(reader.WaitForData(1ms));
  for (int i = 0; i < 10; ++i) {
    msg::system::Heartbeat beat;
    beat.instance_id(42);  // one instance
    beat.pid(static_cast<uint32_t>(i));
    writer.Write(beat);
  }
  EXPECT_TRUE(reader.WaitForData(1ms));
  std::vector<uint32_t> pids;
  msg::system::Heartbeat beat;
  SampleMeta meta;
  while (reader.Take(&beat, &meta)) pids.push_back(beat.pid());
  EXPECT_EQ(pids, (std::vector<uint32_t>{2, 3, 4, 5, 6, 7, 8, 9}));
  EXPECT_EQ(reader.samples_lost(), 0u);
}

TEST(InProcessBusTest, WaitUntilIdleCoversSamplesWrittenByCallbacks) {
  InProcessBus bus;
  Publisher<msg::plan::PlanCancel> relay_out(bus, topics::kPlanCancel);
  // A relay: every label batch makes a cancel, as a node's callback publishing in turn.
  Subscriber<msg::blocks::BlockLabelBatch> relay(
      bus, topics::kBlockLabels,
      [&relay_out](const msg::blocks::BlockLabelBatch& b, const SampleMeta&) {
        msg::plan::PlanCancel cancel;
        cancel.request_id(std::to_string(b.region().x()));
        relay_out.Write(cancel);
      });
  Received<msg::plan::PlanCancel> cancels;
  Subscriber<msg::plan::PlanCancel> reader(bus, topics::kPlanCancel, cancels.Callback());
  Publisher<msg::blocks::BlockLabelBatch> writer(bus, topics::kBlockLabels);
  for (int x = 0; x < 50; ++x) writer.Write(Labels(x, 1));
  ASSERT_TRUE(bus.WaitUntilIdle());
  ASSERT_EQ(cancels.samples.size(), 50u);
  EXPECT_EQ(cancels.samples.back().request_id(), "49");
}

TEST(InProcessBusTest, ADestroyedReaderGetsNoMoreCallbacks) {
  InProcessBus bus;
  Publisher<msg::blocks::BlockLabelBatch> writer(bus, topics::kBlockLabels);
  std::atomic<int> calls{0};
  {
    Subscriber<msg::blocks::BlockLabelBatch> reader(
        bus, topics::kBlockLabels,
        [&calls](const msg::blocks::BlockLabelBatch&, const SampleMeta&) { ++calls; });
    writer.Write(Labels(1, 1));
    ASSERT_TRUE(bus.WaitUntilIdle());
    EXPECT_EQ(calls.load(), 1);
  }
  EXPECT_EQ(writer.MatchedSubscribers(), 0u);
  writer.Write(Labels(1, 2));
  ASSERT_TRUE(bus.WaitUntilIdle());
  EXPECT_EQ(calls.load(), 1);
}

TEST(InProcessBusTest, RejectsUnknownProfilesTypeClashesAndContentFilters) {
  InProcessBus bus;
  try {
    Publisher<msg::plan::PlanCancel> writer(bus, topics::kPlanCancel, "no_such_profile");
    FAIL() << "an unknown QoS profile must throw";
  } catch (const TransportError& e) {
    EXPECT_NE(std::string(e.what()).find("QoS profile 'no_such_profile' (data_writer, topic "
                                         "terrain/plan_cancel) not found"),
              std::string::npos)
        << e.what();
  }
  Publisher<msg::plan::PlanCancel> cancels(bus, topics::kPlanCancel);
  try {
    Subscriber<msg::blocks::BlockLabelBatch> clash(
        bus, Topic<msg::blocks::BlockLabelBatch>{topics::kPlanCancel.name, "map_state"});
    FAIL() << "a second type on a topic must throw";
  } catch (const TransportError& e) {
    EXPECT_NE(std::string(e.what()).find("already exists with type"), std::string::npos)
        << e.what();
  }
  const ContentFilter filter{"shard >= %0 AND shard <= %1", {"0", "31"}};
  try {
    Subscriber<msg::blocks::BlockFeatureBatch> filtered(bus, topics::kBlockFeatures, {}, "",
                                                        &filter);
    FAIL() << "a content filter must throw";
  } catch (const TransportError& e) {
    EXPECT_NE(std::string(e.what()).find("not supported by the in-process bus"), std::string::npos)
        << e.what();
  }
  const ContentFilter empty;
  EXPECT_NO_THROW(
      Subscriber<msg::blocks::BlockFeatureBatch>(bus, topics::kBlockFeatures, {}, "", &empty));
  try {
    InProcessBus missing("/nonexistent/profiles.xml");
    FAIL() << "a missing profiles file must throw";
  } catch (const TransportError& e) {
    EXPECT_NE(std::string(e.what()).find("'/nonexistent/profiles.xml' cannot be opened"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace transport
}  // namespace terrain
