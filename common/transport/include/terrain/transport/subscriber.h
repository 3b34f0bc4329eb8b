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

template <typename T>
class Subscriber {
 public:
  using Callback = std::function<void(const T& sample, const SampleMeta& meta)>;

  // Without a callback, samples are read with Take().
  Subscriber(Bus& bus, const Topic<T>& topic, Callback callback = {},
             const std::string& qos_profile = "", const ContentFilter* filter = nullptr)
      : endpoint_(bus.CreateReader(
            topic.name, eprosima::fastdds::dds::TypeSupport(new typename DdsType<T>::PubSubType()),
            qos_profile.empty() ? topic.qos_profile : qos_profile, filter,
            callback ? RawSampleCallback([callback](const void* sample, const SampleMeta& meta) {
                         callback(*static_cast<const T*>(sample), meta);
                       })
                     : RawSampleCallback())) {}

  bool Take(T* sample, SampleMeta* meta = nullptr) { return endpoint_->Take(sample, meta); }
  bool WaitForData(std::chrono::milliseconds timeout) { return endpoint_->WaitForData(timeout); }
  size_t MatchedPublishers() const { return endpoint_->MatchedWriters(); }
  bool WaitForPublishers(size_t count, std::chrono::milliseconds timeout) const {
    return endpoint_->WaitForWriters(count, timeout);
  }
  uint64_t samples_lost() const { return endpoint_->samples_lost(); }

 private:
  std::unique_ptr<ReaderEndpoint> endpoint_;
};

}  // namespace transport
}  // namespace terrain
