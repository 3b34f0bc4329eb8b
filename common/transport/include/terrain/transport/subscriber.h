#pragma once
// Typed DDS reader, with a callback (called on a DDS listener thread; keep it short or hand
// the sample to a queue) or polled with Take().
//
//   Subscriber<terrain::msg::slam::CameraPose> poses(participant, topics::kCameraPose,
//       [](const terrain::msg::slam::CameraPose& pose, const SampleMeta&) { ... });
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "terrain/transport/participant.h"
#include "terrain/transport/topics.h"

namespace terrain {
namespace transport {

struct SampleMeta {
  int64_t source_timestamp_ns = 0;    // writer's clock at write()
  int64_t reception_timestamp_ns = 0; // reader's clock at arrival
  std::string writer_guid;            // identifies the publishing writer
};

// Content filter on the reader (e.g. classifier shards): "shard >= %0 AND shard <= %1".
struct ContentFilter {
  std::string expression;
  std::vector<std::string> parameters;
};

// Untyped part of a reader (implemented once in subscriber.cpp).
class ReaderHandle {
 public:
  // `on_sample` receives a pointer to a sample of the reader's type, owned by the handle.
  using RawCallback = std::function<void(const void* sample, const SampleMeta& meta)>;
  ReaderHandle(Participant& participant, const std::string& topic_name,
               eprosima::fastdds::dds::TypeSupport type, const std::string& qos_profile,
               const ContentFilter* filter, RawCallback on_sample);
  ~ReaderHandle();
  ReaderHandle(const ReaderHandle&) = delete;
  ReaderHandle& operator=(const ReaderHandle&) = delete;

  // Takes the next valid sample into `sample` (of the reader's type); false if none.
  bool Take(void* sample, SampleMeta* meta);
  bool WaitForData(std::chrono::milliseconds timeout);
  size_t MatchedWriters() const;
  bool WaitForWriters(size_t count, std::chrono::milliseconds timeout) const;
  uint64_t samples_lost() const;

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
  Subscriber(Participant& participant, const Topic<T>& topic, Callback callback = {},
             const std::string& qos_profile = "", const ContentFilter* filter = nullptr)
      : handle_(participant, topic.name,
                eprosima::fastdds::dds::TypeSupport(new typename DdsType<T>::PubSubType()),
                qos_profile.empty() ? topic.qos_profile : qos_profile, filter,
                callback ? ReaderHandle::RawCallback(
                               [callback](const void* sample, const SampleMeta& meta) {
                                 callback(*static_cast<const T*>(sample), meta);
                               })
                         : ReaderHandle::RawCallback()) {}

  bool Take(T* sample, SampleMeta* meta = nullptr) { return handle_.Take(sample, meta); }
  bool WaitForData(std::chrono::milliseconds timeout) { return handle_.WaitForData(timeout); }
  size_t MatchedPublishers() const { return handle_.MatchedWriters(); }
  bool WaitForPublishers(size_t count, std::chrono::milliseconds timeout) const {
    return handle_.WaitForWriters(count, timeout);
  }
  uint64_t samples_lost() const { return handle_.samples_lost(); }

 private:
  ReaderHandle handle_;
};

}  // namespace transport
}  // namespace terrain
