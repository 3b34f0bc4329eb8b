#include "terrain/transport/raw_topic.h"

#include <cstring>

#include <fastdds/rtps/common/SerializedPayload.h>

#include "terrain/transport/topics.h"

namespace terrain {
namespace transport {
namespace {

namespace dds = eprosima::fastdds::dds;
using eprosima::fastrtps::rtps::InstanceHandle_t;
using eprosima::fastrtps::rtps::SerializedPayload_t;

template <typename T>
std::unique_ptr<dds::TopicDataType> Make() {
  return std::make_unique<typename DdsType<T>::PubSubType>();
}

// The generated TopicDataType of one of our type names, or null.
std::unique_ptr<dds::TopicDataType> TypedFor(const std::string& name) {
  if (name == "terrain::msg::sensor::RgbdFrame") return Make<msg::sensor::RgbdFrame>();
  if (name == "terrain::msg::slam::CameraPose") return Make<msg::slam::CameraPose>();
  if (name == "terrain::msg::blocks::BlockFeatureBatch") return Make<msg::blocks::BlockFeatureBatch>();
  if (name == "terrain::msg::blocks::BlockLabelBatch") return Make<msg::blocks::BlockLabelBatch>();
  if (name == "terrain::msg::blocks::VoxelColumns") return Make<msg::blocks::VoxelColumns>();
  if (name == "terrain::msg::grid::GridTile") return Make<msg::grid::GridTile>();
  if (name == "terrain::msg::grid::GridQueryRequest") return Make<msg::grid::GridQueryRequest>();
  if (name == "terrain::msg::grid::GridQueryReply") return Make<msg::grid::GridQueryReply>();
  if (name == "terrain::msg::plan::PlanRequest") return Make<msg::plan::PlanRequest>();
  if (name == "terrain::msg::plan::PlanCancel") return Make<msg::plan::PlanCancel>();
  if (name == "terrain::msg::plan::PlanResult") return Make<msg::plan::PlanResult>();
  if (name == "terrain::msg::plan::PlanProgress") return Make<msg::plan::PlanProgress>();
  if (name == "terrain::msg::system::Heartbeat") return Make<msg::system::Heartbeat>();
  return nullptr;
}

// The participant must register `type_name` as raw (or not at all yet).
void CheckRawRegistration(Participant& participant, const std::string& type_name,
                          const std::string& topic_name) {
  dds::TypeSupport existing = participant.dds().find_type(type_name);
  if (!existing.empty() && dynamic_cast<RawPubSubType*>(existing.get()) == nullptr) {
    throw TransportError("topic " + topic_name + ": type " + type_name +
                         " is already registered as a typed type on this participant; raw "
                         "access needs a participant of its own");
  }
}

}  // namespace

bool IsKnownTypeName(const std::string& type_name) { return TypedFor(type_name) != nullptr; }

RawPubSubType::RawPubSubType(const std::string& type_name) : typed_(TypedFor(type_name)) {
  setName(type_name.c_str());
  if (typed_) {
    m_typeSize = typed_->m_typeSize;
    m_isGetKeyDefined = typed_->m_isGetKeyDefined;
  } else {
    m_typeSize = 4 + 1024;  // grows as needed (payload pools reallocate)
    m_isGetKeyDefined = false;
  }
}

RawPubSubType::~RawPubSubType() = default;

bool RawPubSubType::serialize(void* data, SerializedPayload_t* payload) {
  const auto* sample = static_cast<const RawSample*>(data);
  const size_t size = sample->payload.size();
  if (size < 4 || size > payload->max_size) return false;
  std::memcpy(payload->data, sample->payload.data(), size);
  payload->length = static_cast<uint32_t>(size);
  // Encapsulation id (big-endian uint16): 0x0000 CDR_BE, 0x0001 CDR_LE.
  payload->encapsulation = (sample->payload[1] & 0x01) != 0 ? CDR_LE : CDR_BE;
  return true;
}

bool RawPubSubType::deserialize(SerializedPayload_t* payload, void* data) {
  auto* sample = static_cast<RawSample*>(data);
  sample->payload.assign(payload->data, payload->data + payload->length);
  return true;
}

std::function<uint32_t()> RawPubSubType::getSerializedSizeProvider(void* data) {
  const auto size = static_cast<uint32_t>(static_cast<const RawSample*>(data)->payload.size());
  return [size]() { return size; };
}

void* RawPubSubType::createData() { return new RawSample(); }

void RawPubSubType::deleteData(void* data) { delete static_cast<RawSample*>(data); }

bool RawPubSubType::getKey(void* data, InstanceHandle_t* handle, bool force_md5) {
  if (!m_isGetKeyDefined || !typed_) return false;
  auto* sample = static_cast<RawSample*>(data);
  // Deserialize with the generated type and let it compute the real key. The payload only
  // borrows the sample's bytes (data is reset before the payload's destructor frees it).
  SerializedPayload_t payload;
  payload.data = sample->payload.data();
  payload.length = static_cast<uint32_t>(sample->payload.size());
  payload.max_size = payload.length;
  struct Release {
    SerializedPayload_t& p;
    ~Release() { p.data = nullptr; p.length = 0; p.max_size = 0; }
  } release{payload};
  std::lock_guard<std::mutex> lock(key_mutex_);
  void* typed_sample = typed_->createData();
  bool ok = false;
  try {
    // typed_ is a SafePubSubType (no throw); getKey serialises the key fields of a decoded sample.
    ok = typed_->deserialize(&payload, typed_sample);
    if (ok) ok = typed_->getKey(typed_sample, handle, force_md5);
  } catch (const std::exception&) {
    ok = false;
  }
  typed_->deleteData(typed_sample);
  return ok;
}

RawSubscriber::RawSubscriber(Participant& participant, const std::string& topic_name,
                             const std::string& type_name, const std::string& qos_profile,
                             Callback callback)
    : topic_name_(topic_name) {
  CheckRawRegistration(participant, type_name, topic_name);
  ReaderHandle::RawCallback raw;
  if (callback) {
    raw = [callback](const void* sample, const SampleMeta& meta) {
      callback(*static_cast<const RawSample*>(sample), meta);
    };
  }
  handle_ = std::make_unique<ReaderHandle>(participant, topic_name,
                                           dds::TypeSupport(new RawPubSubType(type_name)),
                                           qos_profile, nullptr, std::move(raw));
}

RawPublisher::RawPublisher(Participant& participant, const std::string& topic_name,
                           const std::string& type_name, const std::string& qos_profile)
    : topic_name_(topic_name) {
  CheckRawRegistration(participant, type_name, topic_name);
  handle_ = std::make_unique<WriterHandle>(participant, topic_name,
                                           dds::TypeSupport(new RawPubSubType(type_name)),
                                           qos_profile);
}

}  // namespace transport
}  // namespace terrain
