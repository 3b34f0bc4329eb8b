#pragma once
// Typed reader on any Bus (bus.h), with a callback (called on a DDS listener thread; keep it short or hand
// the sample to a queue) or polled with Take().
//
//   Subscriber<terrain::msg::slam::CameraPose> poses(bus, topics::kCameraPose,
//       [](const terrain::msg::slam::CameraPose& pose, const SampleMeta&) { ... });
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "terrain/transport/bus.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/topics.h"

namespace terrain {
namespace transport {

// The Fast DDS reader (Participant::CreateReader; RawSubscriber uses it directly).
class ReaderHandle final : public ReaderEndpoint {
 public:
  using RawCallback = RawSampleCallback;
  ReaderHandle(Participant& participant, const std::string& topic_name,
               eprosima::fastdds::dds::TypeSupport type, const std::string& qos_profile,
               const ContentFilter* filter, RawCallback on_sample);
  ~ReaderHandle() override;
  ReaderHandle(const ReaderHandle&) = delete;
  ReaderHandle& operator=(const ReaderHandle&) = delete;

  bool Take(void* sample, SampleMeta* meta) override;
  bool WaitForData(std::chrono::milliseconds timeout) override;
  size_t MatchedWriters() const override;
  bool WaitForWriters(size_t count, std::chrono::milliseconds timeout) const override;
  uint64_t samples_lost() const override;

 private:
  class Listener;
  Participant& participant_;
  std::string topic_name_;
  eprosima::fastdds::dds::TypeSupport type_;
  RawCallback on_sample_;
  std::unique_ptr<Listener> listener_;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;  // owned by the participant's subscriber
};

// Tag of the Subscriber constructor whose callback takes the sample's contents (see there).
struct MoveFromSample {};
constexpr MoveFromSample kMoveFromSample{};

template <typename T>
class Subscriber {
 public:
  using Callback = std::function<void(const T& sample, const SampleMeta& meta)>;
  using MovingCallback = std::function<void(T&& sample, const SampleMeta& meta)>;

  // Without a callback, samples are read with Take().
  Subscriber(Bus& bus, const Topic<T>& topic, Callback callback = {},
             const std::string& qos_profile = "", const ContentFilter* filter = nullptr)
      : Subscriber(Raw{}, bus, topic,
                   callback ? RawSampleCallback([callback](const void* sample, const SampleMeta& meta) {
                     callback(*static_cast<const T*>(sample), meta);
                   })
                            : RawSampleCallback(),
                   qos_profile, filter) {}

  // A callback that may move from the sample (a frame's images, a batch's blocks: kept without
  // a copy). Both endpoints allow it: the sample is the endpoint's own buffer (Fast DDS's
  // take_next_sample deserialises into it again, resizing what was moved out; the in-process
  // bus decodes a fresh one per delivery) and is not read after the call.
  Subscriber(Bus& bus, const Topic<T>& topic, MoveFromSample, MovingCallback callback,
             const std::string& qos_profile = "", const ContentFilter* filter = nullptr)
      : Subscriber(Raw{}, bus, topic, RawSampleCallback([callback](const void* sample, const SampleMeta& meta) {
                     callback(std::move(*static_cast<T*>(const_cast<void*>(sample))), meta);
                   }),
                   qos_profile, filter) {}

  bool Take(T* sample, SampleMeta* meta = nullptr) { return endpoint_->Take(sample, meta); }
  bool WaitForData(std::chrono::milliseconds timeout) { return endpoint_->WaitForData(timeout); }
  size_t MatchedPublishers() const { return endpoint_->MatchedWriters(); }
  bool WaitForPublishers(size_t count, std::chrono::milliseconds timeout) const {
    return endpoint_->WaitForWriters(count, timeout);
  }
  uint64_t samples_lost() const { return endpoint_->samples_lost(); }

  // Replaces the reader by a new one when it had writers and has lost them all (a link cut for
  // longer than the lease, the writers' processes gone); returns true when it did. Call it
  // from the owner's thread, never from the callback, and not concurrently with the calls
  // above. Why: over a lossy link Fast DDS 2.9.1 leaves such a reader in a state it does not
  // recover from once its writers are matched again. The fragments of a sample in flight at
  // the cut stay in its history; a GAP that names them in its bitmap does not remove them
  // (StatefulReader::processGapMsg looks up the fragmented change of `auxSN`, not of the
  // listed sequence number), and then either the reader gets no further sample of that writer
  // (robot_workstation_test's classifier held 83 of 138 regions for good) or the process aborts
  // in DataReaderHistory::update_instance_nts (`vit != instances_.end()`, terrain-grid on
  // reconnection). A new reader has no such state; a transient-local topic replays the current
  // samples to it once the writers are back. With several writers, only the loss of all of
  // them is seen here.
  bool RenewIfWritersLost() {
    const size_t writers = endpoint_->MatchedWriters();
    if (writers > 0) {
      had_writers_ = true;
      return false;
    }
    if (!had_writers_) return false;
    had_writers_ = false;
    endpoint_.reset();  // first: no callback of the old reader runs after this
    endpoint_ = CreateEndpoint();
    ++renewals_;
    return true;
  }
  uint64_t renewals() const { return renewals_; }

 private:
  struct Raw {};  // the constructor both public ones delegate to
  Subscriber(Raw, Bus& bus, const Topic<T>& topic, RawSampleCallback on_sample, const std::string& qos_profile,
             const ContentFilter* filter)
      : bus_(bus),
        topic_name_(topic.name),
        qos_profile_(qos_profile.empty() ? topic.qos_profile : qos_profile),
        has_filter_(filter != nullptr),
        filter_(filter != nullptr ? *filter : ContentFilter{}),
        on_sample_(std::move(on_sample)),
        endpoint_(CreateEndpoint()) {}

  std::unique_ptr<ReaderEndpoint> CreateEndpoint() {
    return bus_.CreateReader(topic_name_,
                             eprosima::fastdds::dds::TypeSupport(new typename DdsType<T>::PubSubType()),
                             qos_profile_, has_filter_ ? &filter_ : nullptr, on_sample_);
  }

  Bus& bus_;
  std::string topic_name_;
  std::string qos_profile_;
  bool has_filter_;
  ContentFilter filter_;
  RawSampleCallback on_sample_;
  std::unique_ptr<ReaderEndpoint> endpoint_;
  bool had_writers_ = false;
  uint64_t renewals_ = 0;
};

}  // namespace transport
}  // namespace terrain
