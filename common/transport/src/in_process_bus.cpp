#include "terrain/transport/in_process_bus.h"

#include <algorithm>
#include <array>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>
#include <thread>
#include <utility>
#include <vector>

#include <fastdds/dds/core/policy/QosPolicies.hpp>
#include <fastrtps/attributes/PublisherAttributes.h>
#include <fastrtps/attributes/SubscriberAttributes.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>

#include "terrain/core/logging.h"
#include "terrain/transport/errors.h"
#include "terrain/transport/participant.h"

namespace terrain {
namespace transport {
namespace {

namespace dds = eprosima::fastdds::dds;
using eprosima::fastrtps::rtps::InstanceHandle_t;
using eprosima::fastrtps::rtps::SerializedPayload_t;
using eprosima::fastrtps::xmlparser::XMLP_ret;
using eprosima::fastrtps::xmlparser::XMLProfileManager;

constexpr const char* kLog = "transport";

using InstanceKey = std::array<uint8_t, 16>;  // the DDS instance handle of a keyed sample

// Durability and history of one endpoint, as its profile defines them.
struct EndpointQos {
  bool transient_local = false;
  bool keep_all = false;
  size_t depth = 1;  // KEEP_LAST samples per instance
};

EndpointQos QosOf(const dds::DurabilityQosPolicy& durability,
                  const dds::HistoryQosPolicy& history) {
  EndpointQos qos;
  qos.transient_local = durability.kind != dds::VOLATILE_DURABILITY_QOS;
  qos.keep_all = history.kind == dds::KEEP_ALL_HISTORY_QOS;
  qos.depth = static_cast<size_t>(std::max(1, history.depth));
  return qos;
}

int64_t NowNanoseconds() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

// A written sample: its CDR bytes, shared by the deliveries of one Write.
struct WrittenSample {
  InstanceKey key{};
  std::vector<uint8_t> bytes;
  SampleMeta meta;
};
using SamplePtr = std::shared_ptr<const WrittenSample>;

// Keeps at most `qos.depth` samples of each instance (oldest dropped), unless KEEP_ALL.
void KeepLast(const EndpointQos& qos, const InstanceKey& key, std::deque<SamplePtr>* samples) {
  if (qos.keep_all) return;
  size_t of_key = 0;
  for (const SamplePtr& s : *samples) of_key += s->key == key ? 1 : 0;
  for (auto it = samples->begin(); it != samples->end() && of_key > qos.depth;) {
    if ((*it)->key == key) {
      it = samples->erase(it);
      --of_key;
    } else {
      ++it;
    }
  }
}

// Deserialises `sample`'s bytes into `data` (of the type support's type).
bool Decode(const dds::TypeSupport& type, const WrittenSample& sample, void* data) {
  SerializedPayload_t payload(static_cast<uint32_t>(sample.bytes.size()));
  std::memcpy(payload.data, sample.bytes.data(), sample.bytes.size());
  payload.length = static_cast<uint32_t>(sample.bytes.size());
  return type->deserialize(&payload, data);
}

}  // namespace

struct WriterState {
  std::string topic;
  std::string guid;
  dds::TypeSupport type;
  EndpointQos qos;
  std::deque<SamplePtr> retained;  // TRANSIENT_LOCAL writers: what late readers get
  std::vector<InstanceKey> written_keys;
};

struct ReaderState {
  std::string topic;
  dds::TypeSupport type;
  EndpointQos qos;
  RawSampleCallback callback;
  std::mutex callback_mutex;    // held while the callback runs
  bool alive = true;            // under callback_mutex
  std::deque<SamplePtr> inbox;  // readers without a callback; under the bus mutex
  std::condition_variable data_cv;
};

class InProcessBus::Impl {
 public:
  explicit Impl(std::string profiles_file) : profiles_file_(std::move(profiles_file)) {
    LoadProfiles(profiles_file_);
    thread_ = std::thread([this] { DeliveryLoop(); });
  }

  ~Impl() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    work_cv_.notify_all();
    thread_.join();
  }

  EndpointQos WriterQos(const std::string& profile, const std::string& topic) const {
    eprosima::fastrtps::PublisherAttributes attributes;
    if (XMLProfileManager::fillPublisherAttributes(profile, attributes, false) !=
        XMLP_ret::XML_OK) {
      throw TransportError("QoS profile '" + profile + "' (data_writer, topic " + topic +
                           ") not found in " + profiles_file_);
    }
    return QosOf(attributes.qos.m_durability, attributes.topic.historyQos);
  }

  EndpointQos ReaderQos(const std::string& profile, const std::string& topic) const {
    eprosima::fastrtps::SubscriberAttributes attributes;
    if (XMLProfileManager::fillSubscriberAttributes(profile, attributes, false) !=
        XMLP_ret::XML_OK) {
      throw TransportError("QoS profile '" + profile + "' (data_reader, topic " + topic +
                           ") not found in " + profiles_file_);
    }
    return QosOf(attributes.qos.m_durability, attributes.topic.historyQos);
  }

  std::shared_ptr<WriterState> AddWriter(const std::string& topic, dds::TypeSupport type,
                                         const std::string& profile) {
    auto writer = std::make_shared<WriterState>();
    writer->topic = topic;
    writer->type = std::move(type);
    writer->qos = WriterQos(profile, topic);
    std::lock_guard<std::mutex> lock(mutex_);
    CheckType(topic, writer->type);
    writer->guid = "inprocess." + std::to_string(++next_writer_id_);
    topics_[topic].writers.push_back(writer);
    topology_cv_.notify_all();
    return writer;
  }

  std::shared_ptr<ReaderState> AddReader(const std::string& topic, dds::TypeSupport type,
                                         const std::string& profile, RawSampleCallback callback) {
    auto reader = std::make_shared<ReaderState>();
    reader->topic = topic;
    reader->type = std::move(type);
    reader->qos = ReaderQos(profile, topic);
    reader->callback = std::move(callback);
    std::lock_guard<std::mutex> lock(mutex_);
    CheckType(topic, reader->type);
    TopicState& state = topics_[topic];
    state.readers.push_back(reader);
    if (reader->qos.transient_local) {
      for (const auto& writer : state.writers) {
        if (!writer->qos.transient_local) continue;
        for (const SamplePtr& sample : writer->retained) DeliverLocked(reader, sample);
      }
    }
    topology_cv_.notify_all();
    return reader;
  }

  void RemoveWriter(const std::shared_ptr<WriterState>& writer) {
    std::lock_guard<std::mutex> lock(mutex_);
    auto& writers = topics_[writer->topic].writers;
    writers.erase(std::remove(writers.begin(), writers.end(), writer), writers.end());
    topology_cv_.notify_all();
  }

  void RemoveReader(const std::shared_ptr<ReaderState>& reader) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      auto& readers = topics_[reader->topic].readers;
      readers.erase(std::remove(readers.begin(), readers.end(), reader), readers.end());
      topology_cv_.notify_all();
    }
    // After this no callback of the reader runs or will run.
    std::lock_guard<std::mutex> callback_lock(reader->callback_mutex);
    reader->alive = false;
  }

  void Write(WriterState& writer, const void* data) {
    auto sample = std::make_shared<WrittenSample>();
    void* mutable_data = const_cast<void*>(data);  // Fast DDS's type support API is not const
    const uint32_t size = writer.type->getSerializedSizeProvider(mutable_data)();
    SerializedPayload_t payload(size);
    if (!writer.type->serialize(mutable_data, &payload)) {
      throw TransportError("write on " + writer.topic + " failed (sample cannot be serialised)");
    }
    sample->bytes.assign(payload.data, payload.data + payload.length);
    sample->key = KeyOf(writer, mutable_data);
    sample->meta.source_timestamp_ns = NowNanoseconds();
    sample->meta.writer_guid = writer.guid;
    std::lock_guard<std::mutex> lock(mutex_);
    ++written_;
    if (std::find(writer.written_keys.begin(), writer.written_keys.end(), sample->key) ==
        writer.written_keys.end()) {
      writer.written_keys.push_back(sample->key);
    }
    if (writer.qos.transient_local) {
      writer.retained.push_back(sample);
      KeepLast(writer.qos, sample->key, &writer.retained);
    }
    for (const auto& reader : topics_[writer.topic].readers) DeliverLocked(reader, sample);
  }

  void Unregister(WriterState& writer, const void* data) {
    const InstanceKey key = KeyOf(writer, const_cast<void*>(data));
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = std::find(writer.written_keys.begin(), writer.written_keys.end(), key);
    if (it == writer.written_keys.end()) {
      throw TransportError("unregistering an instance on " + writer.topic +
                           " failed (the writer never wrote that key)");
    }
    writer.written_keys.erase(it);
    writer.retained.erase(std::remove_if(writer.retained.begin(), writer.retained.end(),
                                         [&](const SamplePtr& s) { return s->key == key; }),
                          writer.retained.end());
  }

  size_t Count(const std::string& topic, bool readers) {
    std::lock_guard<std::mutex> lock(mutex_);
    const TopicState& state = topics_[topic];
    return readers ? state.readers.size() : state.writers.size();
  }

  bool WaitForCount(const std::string& topic, bool readers, size_t count,
                    std::chrono::milliseconds timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    return topology_cv_.wait_for(lock, timeout, [&] {
      const TopicState& state = topics_[topic];
      return (readers ? state.readers.size() : state.writers.size()) >= count;
    });
  }

  bool Take(ReaderState& reader, void* data, SampleMeta* meta) {
    SamplePtr sample;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (reader.inbox.empty()) return false;
      sample = reader.inbox.front();
      reader.inbox.pop_front();
    }
    if (!Decode(reader.type, *sample, data)) {
      log::Warn(kLog) << "in-process sample on " << reader.topic << " does not decode; dropped";
      return false;
    }
    if (meta != nullptr) {
      *meta = sample->meta;
      meta->reception_timestamp_ns = NowNanoseconds();
    }
    return true;
  }

  bool WaitForData(ReaderState& reader, std::chrono::milliseconds timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    return reader.data_cv.wait_for(lock, timeout, [&] { return !reader.inbox.empty(); });
  }

  bool WaitUntilIdle(std::chrono::milliseconds timeout) {
    std::unique_lock<std::mutex> lock(mutex_);
    return idle_cv_.wait_for(lock, timeout, [&] { return queue_.empty() && !delivering_; });
  }

  uint64_t written() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return written_;
  }
  uint64_t delivered() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return delivered_;
  }

 private:
  struct TopicState {
    std::string type_name;
    std::vector<std::shared_ptr<WriterState>> writers;
    std::vector<std::shared_ptr<ReaderState>> readers;
  };
  struct Delivery {
    std::shared_ptr<ReaderState> reader;
    SamplePtr sample;
  };

  // mutex_ held.
  void CheckType(const std::string& topic, const dds::TypeSupport& type) {
    TopicState& state = topics_[topic];
    if (state.type_name.empty()) state.type_name = type.get_type_name();
    if (state.type_name != type.get_type_name()) {
      throw TransportError("topic " + topic + " already exists with type " + state.type_name +
                           ", not " + type.get_type_name());
    }
  }

  static InstanceKey KeyOf(const WriterState& writer, void* data) {
    InstanceKey key{};
    if (!writer.type->m_isGetKeyDefined) return key;
    InstanceHandle_t handle;
    if (!writer.type->getKey(data, &handle, false)) {
      throw TransportError("write on " + writer.topic + " failed (key cannot be computed)");
    }
    std::memcpy(key.data(), handle.value, key.size());
    return key;
  }

  // mutex_ held: queues `sample` for a callback reader, or into a Take reader's inbox.
  void DeliverLocked(const std::shared_ptr<ReaderState>& reader, const SamplePtr& sample) {
    if (reader->callback) {
      queue_.push_back(Delivery{reader, sample});
      work_cv_.notify_one();
      return;
    }
    reader->inbox.push_back(sample);
    KeepLast(reader->qos, sample->key, &reader->inbox);
    ++delivered_;
    reader->data_cv.notify_all();
  }

  void DeliveryLoop() {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      work_cv_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (stop_) return;
      Delivery delivery = std::move(queue_.front());
      queue_.pop_front();
      delivering_ = true;
      lock.unlock();
      Invoke(delivery);
      delivery = Delivery();  // release the sample before reporting idle
      lock.lock();
      delivering_ = false;
      ++delivered_;
      if (queue_.empty()) idle_cv_.notify_all();
    }
  }

  void Invoke(const Delivery& delivery) {
    ReaderState& reader = *delivery.reader;
    std::lock_guard<std::mutex> callback_lock(reader.callback_mutex);
    if (!reader.alive) return;
    void* data = reader.type->createData();
    if (Decode(reader.type, *delivery.sample, data)) {
      SampleMeta meta = delivery.sample->meta;
      meta.reception_timestamp_ns = NowNanoseconds();
      try {
        reader.callback(data, meta);
      } catch (const std::exception& e) {
        log::Error(kLog) << "callback on " << reader.topic << " threw: " << e.what();
      }
    } else {
      log::Warn(kLog) << "in-process sample on " << reader.topic << " does not decode; dropped";
    }
    reader.type->deleteData(data);
  }

  const std::string profiles_file_;
  mutable std::mutex mutex_;
  std::condition_variable work_cv_;
  std::condition_variable idle_cv_;
  std::condition_variable topology_cv_;
  std::map<std::string, TopicState> topics_;
  std::deque<Delivery> queue_;
  bool delivering_ = false;
  bool stop_ = false;
  uint64_t next_writer_id_ = 0;
  uint64_t written_ = 0;
  uint64_t delivered_ = 0;
  std::thread thread_;
};

namespace {

class InProcessWriter final : public WriterEndpoint {
 public:
  InProcessWriter(std::shared_ptr<InProcessBus::Impl> bus, std::shared_ptr<WriterState> state)
      : bus_(std::move(bus)), state_(std::move(state)) {}
  ~InProcessWriter() override { bus_->RemoveWriter(state_); }

  void Write(const void* sample) override { bus_->Write(*state_, sample); }
  void Unregister(const void* sample) override { bus_->Unregister(*state_, sample); }
  size_t MatchedReaders() const override { return bus_->Count(state_->topic, true); }
  bool WaitForReaders(size_t count, std::chrono::milliseconds timeout) const override {
    return bus_->WaitForCount(state_->topic, true, count, timeout);
  }
  bool WaitForAcknowledgments(std::chrono::milliseconds timeout) override {
    return bus_->WaitUntilIdle(timeout);
  }
  const std::string& topic_name() const override { return state_->topic; }

 private:
  std::shared_ptr<InProcessBus::Impl> bus_;
  std::shared_ptr<WriterState> state_;
};

class InProcessReader final : public ReaderEndpoint {
 public:
  InProcessReader(std::shared_ptr<InProcessBus::Impl> bus, std::shared_ptr<ReaderState> state)
      : bus_(std::move(bus)), state_(std::move(state)) {}
  ~InProcessReader() override { bus_->RemoveReader(state_); }

  bool Take(void* sample, SampleMeta* meta) override { return bus_->Take(*state_, sample, meta); }
  bool WaitForData(std::chrono::milliseconds timeout) override {
    return bus_->WaitForData(*state_, timeout);
  }
  size_t MatchedWriters() const override { return bus_->Count(state_->topic, false); }
  bool WaitForWriters(size_t count, std::chrono::milliseconds timeout) const override {
    return bus_->WaitForCount(state_->topic, false, count, timeout);
  }
  uint64_t samples_lost() const override { return 0; }

 private:
  std::shared_ptr<InProcessBus::Impl> bus_;
  std::shared_ptr<ReaderState> state_;
};

}  // namespace

InProcessBus::InProcessBus(const std::string& profiles_file)
    : impl_(std::make_shared<Impl>(profiles_file.empty() ? DefaultProfilesFile() : profiles_file)) {
}

InProcessBus::~InProcessBus() = default;

std::unique_ptr<WriterEndpoint> InProcessBus::CreateWriter(const std::string& topic_name,
                                                           dds::TypeSupport type,
                                                           const std::string& qos_profile) {
  return std::make_unique<InProcessWriter>(
      impl_, impl_->AddWriter(topic_name, std::move(type), qos_profile));
}

std::unique_ptr<ReaderEndpoint> InProcessBus::CreateReader(const std::string& topic_name,
                                                           dds::TypeSupport type,
                                                           const std::string& qos_profile,
                                                           const ContentFilter* filter,
                                                           RawSampleCallback on_sample) {
  if (filter != nullptr && !filter->expression.empty()) {
    throw TransportError(
        "reader on " + topic_name + ": content filters (\"" + filter->expression +
        "\") are not supported by the in-process bus; test filtered readers over DDS");
  }
  return std::make_unique<InProcessReader>(
      impl_, impl_->AddReader(topic_name, std::move(type), qos_profile, std::move(on_sample)));
}

bool InProcessBus::WaitUntilIdle(std::chrono::milliseconds timeout) {
  return impl_->WaitUntilIdle(timeout);
}

uint64_t InProcessBus::samples_written() const { return impl_->written(); }
uint64_t InProcessBus::samples_delivered() const { return impl_->delivered(); }

}  // namespace transport
}  // namespace terrain
