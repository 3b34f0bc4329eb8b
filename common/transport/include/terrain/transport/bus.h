#pragma once
// The interface every node publishes and subscribes through (Drake's DrakeLcmInterface is the
// model). Two implementations:
//   Participant   (participant.h)     Fast DDS: production, multi-process and system tests;
//   InProcessBus  (in_process_bus.h)  within one process, no network, no domain: node unit tests.
// Typed Publisher<T> / Subscriber<T> (publisher.h, subscriber.h) create their endpoints through
// a Bus; nodes take a `Bus&` and never know which one they run on. A Bus must outlive the
// endpoints made from it.
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <fastdds/dds/topic/TypeSupport.hpp>

namespace terrain {
namespace transport {

struct SampleMeta {
  int64_t source_timestamp_ns = 0;     // writer's clock at write() [ns since the epoch]
  int64_t reception_timestamp_ns = 0;  // reader's clock at arrival [ns since the epoch]
  std::string writer_guid;             // identifies the publishing writer
};

// Content filter on the reader (e.g. classifier shards): "shard >= %0 AND shard <= %1".
struct ContentFilter {
  std::string expression;
  std::vector<std::string> parameters;
};

// Receives a pointer to a sample of the reader's type, owned by the endpoint and valid during
// the call; the endpoint does not read it after the call, so a callback may move from it
// (Subscriber's kMoveFromSample). Callbacks of one reader never run concurrently.
using RawSampleCallback = std::function<void(const void* sample, const SampleMeta& meta)>;

// The writing end of a topic, untyped (Publisher<T> gives it a type).
class WriterEndpoint {
 public:
  virtual ~WriterEndpoint() = default;
  // Throws TransportError if the sample cannot be written (e.g. resources exhausted).
  virtual void Write(const void* sample) = 0;
  // Keyed topics: gives up the instance of the sample's key; once every matched reader has
  // acknowledged, readers that join later no longer get its samples. Throws TransportError
  // when the writer never wrote that key.
  virtual void Unregister(const void* sample) = 0;
  virtual size_t MatchedReaders() const = 0;
  virtual bool WaitForReaders(size_t count, std::chrono::milliseconds timeout) const = 0;
  // Reliable writers: waits until every matched reader acknowledged (received) all samples.
  virtual bool WaitForAcknowledgments(std::chrono::milliseconds timeout) = 0;
  virtual const std::string& topic_name() const = 0;
};

// The reading end of a topic, untyped (Subscriber<T> gives it a type).
class ReaderEndpoint {
 public:
  virtual ~ReaderEndpoint() = default;
  // Readers without a callback: takes the next sample into `sample` (of the reader's type);
  // false if none.
  virtual bool Take(void* sample, SampleMeta* meta) = 0;
  virtual bool WaitForData(std::chrono::milliseconds timeout) = 0;
  virtual size_t MatchedWriters() const = 0;
  virtual bool WaitForWriters(size_t count, std::chrono::milliseconds timeout) const = 0;
  virtual uint64_t samples_lost() const = 0;
};

class Bus {
 public:
  virtual ~Bus() = default;
  // `qos_profile` names a data_writer / data_reader profile of the DDS profiles file
  // (deploy/dds/profiles.xml); throws TransportError when it does not exist or the endpoint
  // cannot be created.
  virtual std::unique_ptr<WriterEndpoint> CreateWriter(const std::string& topic_name,
                                                       eprosima::fastdds::dds::TypeSupport type,
                                                       const std::string& qos_profile) = 0;
  // `filter` may be null; `on_sample` empty: samples are read with Take().
  virtual std::unique_ptr<ReaderEndpoint> CreateReader(const std::string& topic_name,
                                                       eprosima::fastdds::dds::TypeSupport type,
                                                       const std::string& qos_profile,
                                                       const ContentFilter* filter,
                                                       RawSampleCallback on_sample) = 0;
};

}  // namespace transport
}  // namespace terrain
