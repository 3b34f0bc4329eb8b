#include "terrain/transport/shm_ports.h"

#include <filesystem>
#include <set>
#include <system_error>

namespace terrain {
namespace transport {

uint32_t MetatrafficUnicastPort(const PortMapping& mapping, int domain_id, int participant_id) {
  return mapping.port_base + mapping.domain_id_gain * static_cast<uint32_t>(domain_id) +
         mapping.metatraffic_unicast_offset + mapping.participant_id_gain * static_cast<uint32_t>(participant_id);
}

uint32_t UserUnicastPort(const PortMapping& mapping, int domain_id, int participant_id) {
  return mapping.port_base + mapping.domain_id_gain * static_cast<uint32_t>(domain_id) +
         mapping.user_unicast_offset + mapping.participant_id_gain * static_cast<uint32_t>(participant_id);
}

int UnusedShmParticipantId(const PortMapping& mapping, int domain_id, const std::set<int>& taken_ids,
                           const std::string& shm_dir, const std::string& segment_prefix, int max_participant_id) {
  // The port numbers that have any file: "<prefix>_port<N>", "<prefix>_port<N>_el", "_sl".
  const std::string head = segment_prefix + "_port";
  std::set<uint32_t> taken;
  std::error_code error;
  for (std::filesystem::directory_iterator it(shm_dir, error), end; !error && it != end; it.increment(error)) {
    const std::string name = it->path().filename().string();
    if (name.compare(0, head.size(), head) != 0) continue;
    size_t digits = head.size();
    uint64_t port = 0;
    while (digits < name.size() && name[digits] >= '0' && name[digits] <= '9' && port < 1000000) {
      port = port * 10 + static_cast<uint64_t>(name[digits] - '0');
      ++digits;
    }
    if (digits == head.size()) continue;
    const std::string rest = name.substr(digits);
    if (rest.empty() || rest == "_el" || rest == "_sl") taken.insert(static_cast<uint32_t>(port));
  }
  for (int id = 0; id <= max_participant_id; ++id) {
    if (taken_ids.count(id) == 0 && taken.count(MetatrafficUnicastPort(mapping, domain_id, id)) == 0 &&
        taken.count(UserUnicastPort(mapping, domain_id, id)) == 0) {
      return id;
    }
  }
  return -1;
}

}  // namespace transport
}  // namespace terrain
