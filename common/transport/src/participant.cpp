#include "terrain/transport/participant.h"

#include <cstdlib>
#include <fstream>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

#include "terrain/core/logging.h"
#include "terrain/transport/security.h"
#include "terrain/transport/type_objects.h"

namespace terrain {
namespace transport {
namespace {

namespace dds = eprosima::fastdds::dds;

std::mutex g_profiles_mutex;
std::set<std::string> g_loaded_profiles;

void LoadProfilesOnce(const std::string& path) {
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

}  // namespace

std::string DefaultProfilesFile() {
  if (const char* env = std::getenv("TERRAIN_DDS_PROFILES"); env != nullptr && *env != '\0') {
    return env;
  }
  return std::string(TERRAIN_SOURCE_DIR) + "/deploy/dds/profiles.xml";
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
  LoadProfilesOnce(profiles_file_);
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
  participant_ = factory->create_participant(static_cast<dds::DomainId_t>(domain_id_), qos);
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
  dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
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
