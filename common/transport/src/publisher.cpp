#include "terrain/transport/publisher.h"

#include <thread>

#include <fastdds/dds/publisher/DataWriter.hpp>

namespace terrain {
namespace transport {

namespace dds = eprosima::fastdds::dds;

WriterHandle::WriterHandle(Participant& participant, const std::string& topic_name,
                           dds::TypeSupport type, const std::string& qos_profile)
    : participant_(participant), topic_name_(topic_name) {
  dds::DataWriterQos qos = participant.WriterQos(qos_profile, topic_name);
  // Content filters are evaluated on the reader side only. Writer-side filtering crashes
  // Fast DDS 2.9 on the next write after a filtering reader's process died (SIGKILL), which
  // would take down e.g. terrain-octree whenever a classifier replica is killed
  // (eProsima/Fast-DDS#4878).
  qos.writer_resource_limits().reader_filters_allocation =
      eprosima::fastrtps::ResourceLimitedContainerConfig::fixed_size_configuration(0);
  dds::Topic* topic = participant.GetTopic(topic_name, type);
  writer_ = participant.publisher()->create_datawriter(topic, qos);
  if (writer_ == nullptr) {
    if (participant.secured()) {
      throw TransportError("cannot create writer on " + topic_name + " with QoS profile '" +
                           qos_profile + "': not permitted to publish it by the DDS Security "
                           "permissions of " + participant.security_dir() + " (or inconsistent QoS)");
    }
    throw TransportError("cannot create writer on " + topic_name + " with QoS profile '" +
                         qos_profile + "' (inconsistent QoS?)");
  }
}

WriterHandle::~WriterHandle() {
  if (writer_ != nullptr) participant_.publisher()->delete_datawriter(writer_);
}

void WriterHandle::Write(const void* sample) {
  if (!writer_->write(const_cast<void*>(sample))) {
    throw TransportError("write on " + topic_name_ + " failed (history full or sample too large)");
  }
}

void WriterHandle::Unregister(const void* sample) {
  const ReturnCode_t code = writer_->unregister_instance(const_cast<void*>(sample), eprosima::fastrtps::rtps::c_InstanceHandle_Unknown);
  if (code != ReturnCode_t::RETCODE_OK) {
    throw TransportError("unregistering an instance on " + topic_name_ + " failed (return code " +
                         std::to_string(code()) + ")");
  }
}

size_t WriterHandle::MatchedReaders() const {
  dds::PublicationMatchedStatus status;
  writer_->get_publication_matched_status(status);
  return static_cast<size_t>(status.current_count);
}

bool WriterHandle::WaitForReaders(size_t count, std::chrono::milliseconds timeout) const {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (MatchedReaders() < count) {
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return true;
}

bool WriterHandle::WaitForAcknowledgments(std::chrono::milliseconds timeout) {
  const auto seconds = std::chrono::duration_cast<std::chrono::seconds>(timeout);
  const auto nanos = std::chrono::duration_cast<std::chrono::nanoseconds>(timeout - seconds);
  eprosima::fastrtps::Duration_t max_wait(static_cast<int32_t>(seconds.count()),
                                          static_cast<uint32_t>(nanos.count()));
  return writer_->wait_for_acknowledgments(max_wait) == ReturnCode_t::RETCODE_OK;
}

}  // namespace transport
}  // namespace terrain
