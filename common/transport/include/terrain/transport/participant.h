#pragma once
// A DDS domain participant configured from TransportOptions and the XML profiles file: the
// Fast DDS Bus (bus.h). Owns the DDS publisher/subscriber entities and the topics; typed
// Publisher<T> and Subscriber<T> (publisher.h, subscriber.h) create their writers and readers
// through it. A Participant must outlive the Publishers and Subscribers made from it.
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/ContentFilteredTopic.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include "common/transport/transport_options.pb.h"
#include "terrain/transport/bus.h"
#include "terrain/transport/errors.h"

namespace terrain {
namespace transport {

// The profiles file used when TransportOptions.profiles_file is empty:
// $TERRAIN_DDS_PROFILES, else the installed dds/profiles.xml (terrain/core/resources.h).
std::string DefaultProfilesFile();

// Loads a DDS profiles file into Fast DDS, once per process and path. Throws TransportError
// naming the file when it cannot be opened or is not valid Fast DDS XML.
void LoadProfiles(const std::string& path);

// Turns Fast DDS's intraprocess delivery off for this process: samples between two participants
// of the process then go through the transports (shared memory, UDP) as between processes. Call
// it before the first Participant in a process that holds more than one participant on a domain.
// Fast DDS 2.9.1 delivers intraprocess from a writer to a reader of another participant of the
// process until that participant's discovery has told the writer the reader is gone; a reader
// deleted in that window is used after it was freed (terrain-foxglove-bridge's heartbeat writer and
// its raw participant's heartbeat reader at shutdown, behind a Discovery Server: SIGSEGV in
// StatelessWriter::intraprocess_delivery).
void DisableIntraprocessDelivery();

// Applies the environment overrides (TERRAIN_DDS_DOMAIN, TERRAIN_DDS_SECURITY) to `options`.
TransportOptions WithEnvironmentOverrides(TransportOptions options);

class Participant final : public Bus {
 public:
  // Throws TransportError naming the file or profile when the XML cannot be loaded or the
  // participant profile does not exist. With options.security_dir set, the participant is
  // secured (security.h); a missing or malformed security file throws naming the file, and
  // credentials Fast DDS rejects throw naming the directory.
  explicit Participant(const TransportOptions& options);
  ~Participant() override;
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  // Bus: a DDS data writer / data reader (publisher.h, subscriber.h).
  std::unique_ptr<WriterEndpoint> CreateWriter(const std::string& topic_name,
                                               eprosima::fastdds::dds::TypeSupport type,
                                               const std::string& qos_profile) override;
  std::unique_ptr<ReaderEndpoint> CreateReader(const std::string& topic_name,
                                               eprosima::fastdds::dds::TypeSupport type,
                                               const std::string& qos_profile,
                                               const ContentFilter* filter,
                                               RawSampleCallback on_sample) override;

  int domain_id() const { return domain_id_; }
  const std::string& profiles_file() const { return profiles_file_; }
  // DDS Security: on when TransportOptions.security_dir was set (that directory).
  bool secured() const { return !security_dir_.empty(); }
  const std::string& security_dir() const { return security_dir_; }
  eprosima::fastdds::dds::DomainParticipant& dds() { return *participant_; }

  // QoS of a data_writer / data_reader profile; throws TransportError if it does not exist.
  eprosima::fastdds::dds::DataWriterQos WriterQos(const std::string& profile,
                                                  const std::string& topic_name) const;
  eprosima::fastdds::dds::DataReaderQos ReaderQos(const std::string& profile,
                                                  const std::string& topic_name) const;

  // The topic of that name, created on first use with the given type (registered once).
  eprosima::fastdds::dds::Topic* GetTopic(const std::string& topic_name,
                                          eprosima::fastdds::dds::TypeSupport type);
  // A content-filtered view of a topic (SQL-like `expression` with %0.. parameters).
  eprosima::fastdds::dds::ContentFilteredTopic* GetFilteredTopic(
      const std::string& filtered_name, eprosima::fastdds::dds::Topic* related,
      const std::string& expression, const std::vector<std::string>& parameters);

  eprosima::fastdds::dds::Publisher* publisher() { return publisher_; }
  eprosima::fastdds::dds::Subscriber* subscriber() { return subscriber_; }

 private:
  int domain_id_ = 0;
  int chosen_participant_id_ = -1;  // set here to avoid left-over SHM ports (shm_ports.h); -1: Fast DDS's
  std::string profiles_file_;
  std::string security_dir_;
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;  // owned by the factory
  eprosima::fastdds::dds::Publisher* publisher_ = nullptr;            // owned by participant_
  eprosima::fastdds::dds::Subscriber* subscriber_ = nullptr;          // owned by participant_
  std::mutex mutex_;
  std::map<std::string, eprosima::fastdds::dds::Topic*> topics_;
  std::map<std::string, eprosima::fastdds::dds::ContentFilteredTopic*> filtered_topics_;
};

}  // namespace transport
}  // namespace terrain
