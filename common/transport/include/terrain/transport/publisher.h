#pragma once
// Typed DDS writer: Publisher<terrain::msg::sensor::RgbdFrame> frames(participant, topics::kFrames);
#include <chrono>
#include <memory>
#include <string>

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

// Untyped part of a writer (implemented once in publisher.cpp).
class WriterHandle {
 public:
  WriterHandle(Participant& participant, const std::string& topic_name,
               eprosima::fastdds::dds::TypeSupport type, const std::string& qos_profile);
  ~WriterHandle();
  WriterHandle(const WriterHandle&) = delete;
  WriterHandle& operator=(const WriterHandle&) = delete;

  // Throws TransportError if the writer rejects the sample (e.g. resources exhausted).
  void Write(const void* sample);
  // Keyed topics: gives up the instance of the sample's key. Once every matched reader has
  // acknowledged the unregistration, the instance's samples leave the writer's history, so
  // readers that join later no longer get them (how a transient-local writer bounds what it
  // keeps). Throws TransportError when the writer never wrote that key.
  void Unregister(const void* sample);
  size_t MatchedReaders() const;
  bool WaitForReaders(size_t count, std::chrono::milliseconds timeout) const;
  // Reliable writers: waits until every matched reader acknowledged all samples.
  bool WaitForAcknowledgments(std::chrono::milliseconds timeout);
  const std::string& topic_name() const { return topic_name_; }

 private:
  Participant& participant_;
  std::string topic_name_;
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;  // owned by the participant's publisher
};

template <typename T>
class Publisher {
 public:
  // `qos_profile` empty: the topic's default profile.
  Publisher(Participant& participant, const Topic<T>& topic, const std::string& qos_profile = "")
      : handle_(participant, topic.name,
                eprosima::fastdds::dds::TypeSupport(new typename DdsType<T>::PubSubType()),
                qos_profile.empty() ? topic.qos_profile : qos_profile) {}

  void Write(const T& sample) { handle_.Write(&sample); }
  // See WriterHandle::Unregister (only the key fields of `sample` matter).
  void Unregister(const T& sample) { handle_.Unregister(&sample); }
  size_t MatchedSubscribers() const { return handle_.MatchedReaders(); }
  bool WaitForSubscribers(size_t count, std::chrono::milliseconds timeout) const {
    return handle_.WaitForReaders(count, timeout);
  }
  bool WaitForAcknowledgments(std::chrono::milliseconds timeout) {
    return handle_.WaitForAcknowledgments(timeout);
  }

 private:
  WriterHandle handle_;
};

}  // namespace transport
}  // namespace terrain
