#pragma once
// Raw DDS access for tools that handle every topic without knowing its C++ type (recorder,
// replayer): RawSubscriber receives the serialized CDR payload of a sample exactly as it came
// off the wire (4-byte encapsulation header included, fragments reassembled), RawPublisher
// writes such payloads back unchanged.
//
//   RawSubscriber frames(participant, "terrain/frames", "terrain::msg::sensor::RgbdFrame",
//                        "sensor_stream", [](const RawSample& s, const SampleMeta&) { ... });
//
// The type is registered under its real name (so typed peers match), and keyed types compute
// their real instance key (by deserializing with the generated type), so keep-last-per-key and
// transient-local late joiners work as with typed writers.
//
// A participant must not mix raw and typed access to the same type name: the first
// registration of a name wins for every topic of that type. Use a separate Participant for
// the raw topics (the constructors throw TransportError when they find a typed registration).
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include <fastdds/dds/topic/TopicDataType.hpp>

#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace transport {

// One serialized sample: CDR encapsulation header (4 bytes) followed by the CDR data.
struct RawSample {
  std::vector<uint8_t> payload;
};

// True for the type names of our wire types (topics.h), e.g. "terrain::msg::grid::GridTile".
bool IsKnownTypeName(const std::string& type_name);

// TopicDataType that copies payload bytes. For a type name of ours, sizes and key come from
// the generated type; any other name is treated as an unkeyed type.
class RawPubSubType : public eprosima::fastdds::dds::TopicDataType {
 public:
  explicit RawPubSubType(const std::string& type_name);
  ~RawPubSubType() override;

  bool serialize(void* data, eprosima::fastrtps::rtps::SerializedPayload_t* payload) override;
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override;
  std::function<uint32_t()> getSerializedSizeProvider(void* data) override;
  void* createData() override;
  void deleteData(void* data) override;
  bool getKey(void* data, eprosima::fastrtps::rtps::InstanceHandle_t* handle,
              bool force_md5 = false) override;

 private:
  std::unique_ptr<eprosima::fastdds::dds::TopicDataType> typed_;  // generated type, or null
  std::mutex key_mutex_;  // the generated getKey uses a member buffer
};

class RawSubscriber {
 public:
  using Callback = std::function<void(const RawSample& sample, const SampleMeta& meta)>;
  // Without a callback, samples are read with Take(). Throws TransportError.
  RawSubscriber(Participant& participant, const std::string& topic_name,
                const std::string& type_name, const std::string& qos_profile,
                Callback callback = {});

  bool Take(RawSample* sample, SampleMeta* meta = nullptr) { return handle_->Take(sample, meta); }
  bool WaitForData(std::chrono::milliseconds timeout) { return handle_->WaitForData(timeout); }
  size_t MatchedPublishers() const { return handle_->MatchedWriters(); }
  bool WaitForPublishers(size_t count, std::chrono::milliseconds timeout) const {
    return handle_->WaitForWriters(count, timeout);
  }
  uint64_t samples_lost() const { return handle_->samples_lost(); }
  const std::string& topic_name() const { return topic_name_; }

 private:
  std::string topic_name_;
  std::unique_ptr<ReaderHandle> handle_;
};

class RawPublisher {
 public:
  RawPublisher(Participant& participant, const std::string& topic_name,
               const std::string& type_name, const std::string& qos_profile);

  // Throws TransportError if the writer rejects the sample.
  void Write(const RawSample& sample) { handle_->Write(&sample); }
  size_t MatchedSubscribers() const { return handle_->MatchedReaders(); }
  bool WaitForSubscribers(size_t count, std::chrono::milliseconds timeout) const {
    return handle_->WaitForReaders(count, timeout);
  }
  bool WaitForAcknowledgments(std::chrono::milliseconds timeout) {
    return handle_->WaitForAcknowledgments(timeout);
  }
  const std::string& topic_name() const { return topic_name_; }

 private:
  std::string topic_name_;
  std::unique_ptr<WriterHandle> handle_;
};

}  // namespace transport
}  // namespace terrain
