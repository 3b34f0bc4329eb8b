#include "terrain/core/resources.h"
#include "terrain/transport/participant.h"

#include <cstdlib>
#include <fstream>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/attributes/LibrarySettingsAttributes.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>

#include "terrain/core/logging.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/security.h"
#include "terrain/transport/shm_ports.h"
#include "terrain/transport/subscriber.h"
#include "terrain/transport/type_objects.h"

namespace terrain {
namespace transport {
namespace {

namespace dds = eprosima::fastdds::dds;

std::mutex g_profiles_mutex;
std::set<std::string> g_loaded_profiles;

// Participants of this process are created one at a time, so that each sees the shared-memory
// ports of the one before (UnusedShmParticipantId).
std::mutex g_create_mutex;
// (domain, participant id) this process gave to Fast DDS and did not get back: the ids of
// live participants, and of failed creations (Fast DDS 2.9 keeps those registered: "RTPSParticipant
// with the same ID already exists" on the next try). Under g_create_mutex.
std::map<int, std::set<int>> g_ids_given;

bool UsesSharedMemory(const dds::DomainParticipantQos& qos) {
  if (qos.transport().use_builtin_transports) return true;  // UDPv4 + SHM
  for (const auto& transport : qos.transport().user_transports) {
    if (std::dynamic_pointer_cast<eprosima::fastdds::rtps::SharedMemTransportDescriptor>(transport)) return true;
  }
  return false;
}

// See shm_ports.h: with shared memory and no fixed participant id, take an id none of whose
// ports an earlier (possibly killed) process left in /dev/shm.
// Returns the id chosen, -1 when Fast DDS chooses. g_create_mutex held.
int AvoidLeftOverShmPorts(int domain_id, dds::DomainParticipantQos* qos) {
  if (qos->wire_protocol().participant_id >= 0 || !UsesSharedMemory(*qos)) return -1;
  const auto& port = qos->wire_protocol().port;
  PortMapping mapping;
  mapping.port_base = port.portBase;
  mapping.domain_id_gain = port.domainIDGain;
  mapping.participant_id_gain = port.participantIDGain;
  mapping.metatraffic_unicast_offset = port.offsetd1;
  mapping.user_unicast_offset = port.offsetd3;
  const int id = UnusedShmParticipantId(mapping, domain_id, g_ids_given[domain_id]);
  if (id < 0) {
    log::Warn("transport") << "no participant id of domain " << domain_id
                           << " is free of shared-memory ports in /dev/shm; Fast DDS picks one (a port left by a "
                              "killed process may leave this participant deaf; deploy/dds/clean-stale-shm.py "
                              "removes the ones no process uses)";
    return -1;
  }
  qos->wire_protocol().participant_id = id;
  g_ids_given[domain_id].insert(id);
  log::Debug("transport") << "participant id " << id << " (its shared-memory ports "
                          << MetatrafficUnicastPort(mapping, domain_id, id) << "/"
                          << UserUnicastPort(mapping, domain_id, id) << " are unused)";
  return id;
}

// Every type of ours is registered here (GetTopic), so this is where what discovery announces
// about it is decided. A TopicDataType's auto_fill_type_information (true by default) makes Fast
// DDS 2.9 put the type's XTypes TypeInformation (PID_TYPE_INFORMATION, 0x75) into the
// discovery data of every writer and reader, taken from the TypeObjectFactory that
// RegisterAllTypeObjects fills. Fast DDS 2.9 serialises it as plain XCDR1 behind a CDR
// encapsulation header (the parameter starts 00 01 00 00, then EK_MINIMAL 0xf1 and the hash),
// while XTypes 1.3 and Cyclone DDS 0.10 read it as XCDR2 without one (a DHEADER first); Cyclone
// rejects the parameter ("invalid parameter list (vendor 1.15, version 2.3): pid 75
// (TYPE_INFORMATION) invalid") and with it the whole endpoint: none of our writers or readers
// matched a Cyclone participant (tests/interop). So we do not announce it. The type objects
// stay registered locally (content filters build their DynamicType from the factory; the
// eProsima/Fast-DDS#2184 workaround needs every type known before discovery), and the
// TypeObject/TypeIdentifier parameters (PID_TYPE_OBJECTV1 0x72, PID_TYPE_IDV1 0x69, for
// Fast DDS's discovery-time typing) are still sent: Cyclone ignores those unknown PIDs.
// Fast DDS's endpoint type check, as we read its 2.9 source, then compares the TypeObjects
// between our own participants (both still send them) instead of the TypeInformation, and the
// type names with a Cyclone endpoint, which sends no TypeObject; idlc spells them as fastddsgen
// does ("terrain::msg::grid::GridTile"). transport_test, classifier_node_test (content
// filters) and security_test pass unchanged.
void AnnounceNoTypeInformation(dds::TypeSupport& type) { type->auto_fill_type_information(false); }

}  // namespace

void LoadProfiles(const std::string& path) {
  std::lock_guard<std::mutex> lock(g_profiles_mutex);
  if (g_loaded_profiles.count(path)) return;
  std::ifstream probe(path);
  if (!probe) throw TransportError("DDS profiles file '" + path + "' cannot be opened");
  if (dds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(path) !=
      ReturnCode_t::RETCODE_OK) {
    throw TransportError("DDS profiles file '" + path + "' is not valid Fast DDS XML");
  }
  g_loaded_profiles.insert(path);
}

void DisableIntraprocessDelivery() {
  // The factory loads its default XML profiles once, on first use; load them first so that
  // they cannot set the library settings back afterwards.
  dds::DomainParticipantFactory::get_instance()->load_profiles();
  eprosima::fastrtps::LibrarySettingsAttributes settings =
      eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings();
  settings.intraprocess_delivery = eprosima::fastrtps::INTRAPROCESS_OFF;
  eprosima::fastrtps::xmlparser::XMLProfileManager::library_settings(settings);
}

std::string DefaultProfilesFile() {
  if (const char* env = std::getenv("TERRAIN_DDS_PROFILES"); env != nullptr && *env != '\0') {
    return env;
  }
  return ResourcePath("dds/profiles.xml");
}

TransportOptions WithEnvironmentOverrides(TransportOptions options) {
  if (const char* env = std::getenv("TERRAIN_DDS_DOMAIN"); env != nullptr && *env != '\0') {
    char* end = nullptr;
    const long domain = std::strtol(env, &end, 10);
    if (end == nullptr || *end != '\0' || domain < 0 || domain > 232) {
      throw TransportError(std::string("TERRAIN_DDS_DOMAIN='") + env +
                           "' is not a domain id in 0..232");
    }
    options.set_domain_id(static_cast<int>(domain));
  }
  if (const char* env = std::getenv("TERRAIN_DDS_PARTICIPANT_PROFILE"); env != nullptr && *env != '\0') {
    options.set_participant_profile(env);
  }
  if (const char* env = std::getenv("TERRAIN_DDS_SECURITY"); env != nullptr && *env != '\0') {
    options.set_security_dir(env);
  }
  return options;
}

Participant::Participant(const TransportOptions& options) : domain_id_(options.domain_id()) {
  if (domain_id_ < 0 || domain_id_ > 232) {
    throw TransportError("DDS domain id " + std::to_string(domain_id_) + " is outside 0..232");
  }
  profiles_file_ = options.profiles_file().empty() ? DefaultProfilesFile() : options.profiles_file();
  LoadProfiles(profiles_file_);
  RegisterAllTypeObjects();

  auto* factory = dds::DomainParticipantFactory::get_instance();
  dds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(options.participant_profile(), qos) !=
      ReturnCode_t::RETCODE_OK) {
    throw TransportError("participant profile '" + options.participant_profile() +
                         "' not found in " + profiles_file_);
  }
  if (!options.participant_name().empty()) qos.name(options.participant_name());
  const bool secured = !options.security_dir().empty();
  if (secured) {
    AddSecurityProperties(CheckSecurityDir(options.security_dir()), &qos);
    security_dir_ = options.security_dir();
  }
  {
    std::lock_guard<std::mutex> lock(g_create_mutex);
    chosen_participant_id_ = AvoidLeftOverShmPorts(domain_id_, &qos);
    participant_ = factory->create_participant(static_cast<dds::DomainId_t>(domain_id_), qos);
  }
  if (participant_ == nullptr && secured) {
    throw TransportError(
        "cannot create the secured DDS participant on domain " + std::to_string(domain_id_) +
        " with the security files in '" + options.security_dir() +
        "': Fast DDS rejected them (its SECURITY error above says why; e.g. a certificate or a "
        "document not signed by the CA, permissions for another subject, or a domain the "
        "governance or permissions do not cover)");
  }
  if (participant_ == nullptr) {
    throw TransportError("cannot create DDS participant on domain " + std::to_string(domain_id_) +
                         " with profile '" + options.participant_profile() + "'");
  }
  publisher_ = participant_->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  if (publisher_ == nullptr || subscriber_ == nullptr) {
    factory->delete_participant(participant_);
    throw TransportError("cannot create DDS publisher/subscriber entities");
  }
  log::Debug("transport") << "participant on domain " << domain_id_ << " (profile '"
                          << options.participant_profile() << "', " << profiles_file_ << ")";
  if (secured) {
    log::Info("transport") << "DDS Security on (authentication, access control, encryption; "
                           << options.security_dir() << ")";
  }
}

Participant::~Participant() {
  if (participant_ == nullptr) return;
  participant_->delete_contained_entities();
  const bool deleted =
      dds::DomainParticipantFactory::get_instance()->delete_participant(participant_) == ReturnCode_t::RETCODE_OK;
  if (deleted && chosen_participant_id_ >= 0) {
    std::lock_guard<std::mutex> lock(g_create_mutex);
    g_ids_given[domain_id_].erase(chosen_participant_id_);
  }
}

std::unique_ptr<WriterEndpoint> Participant::CreateWriter(const std::string& topic_name,
                                                          dds::TypeSupport type,
                                                          const std::string& qos_profile) {
  return std::make_unique<WriterHandle>(*this, topic_name, std::move(type), qos_profile);
}

std::unique_ptr<ReaderEndpoint> Participant::CreateReader(const std::string& topic_name,
                                                          dds::TypeSupport type,
                                                          const std::string& qos_profile,
                                                          const ContentFilter* filter,
                                                          RawSampleCallback on_sample) {
  return std::make_unique<ReaderHandle>(*this, topic_name, std::move(type), qos_profile, filter,
                                        std::move(on_sample));
}

dds::DataWriterQos Participant::WriterQos(const std::string& profile,
                                          const std::string& topic_name) const {
  dds::DataWriterQos qos;
  if (publisher_->get_datawriter_qos_from_profile(profile, qos) != ReturnCode_t::RETCODE_OK) {
    throw TransportError("QoS profile '" + profile + "' (data_writer, topic " + topic_name +
                         ") not found in " + profiles_file_);
  }
  return qos;
}

dds::DataReaderQos Participant::ReaderQos(const std::string& profile,
                                          const std::string& topic_name) const {
  dds::DataReaderQos qos;
  if (subscriber_->get_datareader_qos_from_profile(profile, qos) != ReturnCode_t::RETCODE_OK) {
    throw TransportError("QoS profile '" + profile + "' (data_reader, topic " + topic_name +
                         ") not found in " + profiles_file_);
  }
  return qos;
}

dds::Topic* Participant::GetTopic(const std::string& topic_name, dds::TypeSupport type) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (auto it = topics_.find(topic_name); it != topics_.end()) {
    if (it->second->get_type_name() != type.get_type_name()) {
      throw TransportError("topic " + topic_name + " already exists with type " +
                           it->second->get_type_name() + ", not " + type.get_type_name());
    }
    return it->second;
  }
  if (participant_->find_type(type.get_type_name()).empty()) {
    AnnounceNoTypeInformation(type);
    if (type.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
      throw TransportError("cannot register DDS type " + type.get_type_name());
    }
  }
  dds::Topic* topic =
      participant_->create_topic(topic_name, type.get_type_name(), dds::TOPIC_QOS_DEFAULT);
  if (topic == nullptr) throw TransportError("cannot create topic " + topic_name);
  topics_[topic_name] = topic;
  return topic;
}

dds::ContentFilteredTopic* Participant::GetFilteredTopic(
    const std::string& filtered_name, dds::Topic* related, const std::string& expression,
    const std::vector<std::string>& parameters) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (auto it = filtered_topics_.find(filtered_name); it != filtered_topics_.end()) {
    return it->second;
  }
  dds::ContentFilteredTopic* topic =
      participant_->create_contentfilteredtopic(filtered_name, related, expression, parameters);
  if (topic == nullptr) {
    throw TransportError("invalid content filter '" + expression + "' on topic " +
                         related->get_name());
  }
  filtered_topics_[filtered_name] = topic;
  return topic;
}

}  // namespace transport
}  // namespace terrain
