#pragma once
// Typed writer on any Bus (bus.h):
//   Publisher<terrain::msg::sensor::RgbdFrame> frames(bus, topics::kFrames);
#include <chrono>
#include <memory>
#include <string>

#include "terrain/transport/bus.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/topics.h"

namespace eprosima {
namespace fastdds {
namespace dds {
class DataWriter;
}  // namespace dds
}  // namespace fastdds
}  // namespace eprosima

namespace terrain {
namespace transport {

// The Fast DDS writer (Participant::CreateWriter; RawPublisher uses it directly).
class WriterHandle final : public WriterEndpoint {
 public:
  WriterHandle(Participant& participant, const std::string& topic_name,
               eprosima::fastdds::dds::TypeSupport type, const std::string& qos_profile);
  ~WriterHandle() override;
  WriterHandle(const WriterHandle&) = delete;
  WriterHandle& operator=(const WriterHandle&) = delete;

  // See WriterEndpoint. Unregister: once every matched reader has acknowledged the
  // unregistration, the instance's samples leave the writer's history (how a transient-local
  // writer bounds what it keeps).
  void Write(const void* sample) override;
  void Unregister(const void* sample) override;
  size_t MatchedReaders() const override;
  bool WaitForReaders(size_t count, std::chrono::milliseconds timeout) const override;
  bool WaitForAcknowledgments(std::chrono::milliseconds timeout) override;
  const std::string& topic_name() const override { return topic_name_; }

 private:
  Participant& participant_;
  std::string topic_name_;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;  // owned by the participant's publisher
};

template <typename T>
class Publisher {
 public:
  // `qos_profile` empty: the topic's default profile.
  Publisher(Bus& bus, const Topic<T>& topic, const std::string& qos_profile = "")
      : endpoint_(bus.CreateWriter(
            topic.name, eprosima::fastdds::dds::TypeSupport(new typename DdsType<T>::PubSubType()),
            qos_profile.empty() ? topic.qos_profile : qos_profile)) {}

  void Write(const T& sample) { endpoint_->Write(&sample); }
  // See WriterEndpoint::Unregister (only the key fields of `sample` matter).
  void Unregister(const T& sample) { endpoint_->Unregister(&sample); }
  size_t MatchedSubscribers() const { return endpoint_->MatchedReaders(); }
  bool WaitForSubscribers(size_t count, std::chrono::milliseconds timeout) const {
    return endpoint_->WaitForReaders(count, timeout);
  }
  bool WaitForAcknowledgments(std::chrono::milliseconds timeout) {
    return endpoint_->WaitForAcknowledgments(timeout);
  }

 private:
  std::unique_ptr<WriterEndpoint> endpoint_;
};

}  // namespace transport
}  // namespace terrain
