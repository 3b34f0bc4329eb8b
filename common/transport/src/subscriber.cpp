#include "terrain/transport/subscriber.h"

#include <atomic>
#include <mutex>
#include <sstream>
#include <thread>

#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include "terrain/core/logging.h"

namespace terrain {
namespace transport {

namespace dds = eprosima::fastdds::dds;

namespace {

int64_t ToNanoseconds(const eprosima::fastrtps::rtps::Time_t& t) {
  return static_cast<int64_t>(t.seconds()) * 1000000000LL + static_cast<int64_t>(t.nanosec());
}

SampleMeta MetaFrom(const dds::SampleInfo& info) {
  SampleMeta meta;
  meta.source_timestamp_ns = ToNanoseconds(info.source_timestamp);
  meta.reception_timestamp_ns = ToNanoseconds(info.reception_timestamp);
  std::ostringstream guid;
  guid << info.sample_identity.writer_guid();
  meta.writer_guid = guid.str();
  return meta;
}

}  // namespace

// Delivers samples to the callback; callbacks of one reader never run concurrently.
class ReaderHandle::Listener : public dds::DataReaderListener {
 public:
  Listener(dds::TypeSupport type, RawCallback callback, std::string topic_name)
      : type_(std::move(type)), callback_(std::move(callback)), topic_name_(std::move(topic_name)),
        sample_(type_->createData()) {}
  ~Listener() override { type_->deleteData(sample_); }

  void on_data_available(dds::DataReader* reader) override {
    std::lock_guard<std::mutex> lock(mutex_);
    dds::SampleInfo info;
    while (reader->take_next_sample(sample_, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      try {
        callback_(sample_, MetaFrom(info));
      } catch (const std::exception& e) {
        log::Error("transport") << "callback on " << topic_name_ << " threw: " << e.what();
      }
    }
  }

  void on_sample_lost(dds::DataReader*, const dds::SampleLostStatus& status) override {
    lost_.store(static_cast<uint64_t>(status.total_count));
  }

  uint64_t lost() const { return lost_.load(); }

 private:
  dds::TypeSupport type_;
  RawCallback callback_;
  std::string topic_name_;
  void* sample_;
  std::mutex mutex_;
  std::atomic<uint64_t> lost_{0};
};

ReaderHandle::ReaderHandle(Participant& participant, const std::string& topic_name,
                           dds::TypeSupport type, const std::string& qos_profile,
                           const ContentFilter* filter, RawCallback on_sample)
    : participant_(participant), topic_name_(topic_name), type_(type),
      on_sample_(std::move(on_sample)) {
  const dds::DataReaderQos qos = participant.ReaderQos(qos_profile, topic_name);
  dds::Topic* topic = participant.GetTopic(topic_name, type);
  dds::TopicDescription* description = topic;
  if (filter != nullptr && !filter->expression.empty()) {
    std::string filtered_name = topic_name + "|" + filter->expression;
    for (const auto& p : filter->parameters) filtered_name += "|" + p;
    description = participant.GetFilteredTopic(filtered_name, topic, filter->expression,
                                                filter->parameters);
  }
  // Without a callback the listener still counts lost samples, but takes nothing.
  if (on_sample_) {
    listener_ = std::make_unique<Listener>(type_, on_sample_, topic_name);
  }
  const dds::StatusMask mask = on_sample_ ? dds::StatusMask::data_available() << dds::StatusMask::sample_lost()
                                          : dds::StatusMask::none();
  reader_ = participant.subscriber()->create_datareader(description, qos, listener_.get(), mask);
  if (reader_ == nullptr) {
    if (participant.secured()) {
      throw TransportError("cannot create reader on " + topic_name + " with QoS profile '" +
                           qos_profile + "': not permitted to subscribe to it by the DDS Security "
                           "permissions of " + participant.security_dir() + " (or inconsistent QoS)");
    }
    throw TransportError("cannot create reader on " + topic_name + " with QoS profile '" +
                         qos_profile + "' (inconsistent QoS?)");
  }
}

ReaderHandle::~ReaderHandle() {
  if (reader_ != nullptr) {
    reader_->set_listener(nullptr);
    participant_.subscriber()->delete_datareader(reader_);
  }
}

bool ReaderHandle::Take(void* sample, SampleMeta* meta) {
  dds::SampleInfo info;
  while (reader_->take_next_sample(sample, &info) == ReturnCode_t::RETCODE_OK) {
    if (!info.valid_data) continue;
    if (meta != nullptr) *meta = MetaFrom(info);
    return true;
  }
  return false;
}

bool ReaderHandle::WaitForData(std::chrono::milliseconds timeout) {
  const auto seconds = std::chrono::duration_cast<std::chrono::seconds>(timeout);
  const auto nanos = std::chrono::duration_cast<std::chrono::nanoseconds>(timeout - seconds);
  eprosima::fastrtps::Duration_t max_wait(static_cast<int32_t>(seconds.count()),
                                          static_cast<uint32_t>(nanos.count()));
  return reader_->wait_for_unread_message(max_wait);
}

size_t ReaderHandle::MatchedWriters() const {
  dds::SubscriptionMatchedStatus status;
  reader_->get_subscription_matched_status(status);
  return static_cast<size_t>(status.current_count);
}

bool ReaderHandle::WaitForWriters(size_t count, std::chrono::milliseconds timeout) const {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (MatchedWriters() < count) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

uint64_t ReaderHandle::samples_lost() const {
  if (listener_) return listener_->lost();
  dds::SampleLostStatus status;
  reader_->get_sample_lost_status(status);
  return static_cast<uint64_t>(status.total_count);
}

}  // namespace transport
}  // namespace terrain
