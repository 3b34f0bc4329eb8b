#pragma once
// Choosing a participant id whose shared-memory ports no earlier process left behind.
//
// Fast DDS 2.9 (Debian 12) has a restart bug in its shared-memory transport: a process killed
// (SIGKILL, crash) leaves its SHM ports behind; a new participant that gets the same
// participant id opens the same port numbers, finds the old ports unhealthy and re-creates
// them, while the live writers keep pushing into the old segments they still map. The new
// participant matches every writer and receives nothing from them (upstream issues
// eProsima/Fast-DDS #2811, #5053, fix proposed in PR #4728). Measured here: a reader killed
// with SIGKILL and restarted next to a live writer heard nothing in 6 of 16 restarts over
// SHM, 0 of 16 over UDP only. A participant that takes an id none of whose ports has a file
// in /dev/shm never opens an old port, and so never hits it.
#include <cstdint>
#include <set>
#include <string>

namespace terrain {
namespace transport {

// RTPS port mapping (Fast DDS PortParameters; the defaults are the standard's).
struct PortMapping {
  uint32_t port_base = 7400;
  uint32_t domain_id_gain = 250;
  uint32_t participant_id_gain = 2;
  uint32_t metatraffic_unicast_offset = 10;  // offsetd1
  uint32_t user_unicast_offset = 11;         // offsetd3
};

// The two unicast ports [port number] of participant `participant_id` on `domain_id`.
uint32_t MetatrafficUnicastPort(const PortMapping& mapping, int domain_id, int participant_id);
uint32_t UserUnicastPort(const PortMapping& mapping, int domain_id, int participant_id);

// The lowest participant id in [0, max_participant_id] outside `taken` none of whose unicast
// ports has a shared-memory file in `shm_dir` (segment "<segment_prefix>_port<N>" or its lock
// files "_el" / "_sl"); -1 when there is none. `shm_dir` that cannot be read counts as empty.
int UnusedShmParticipantId(const PortMapping& mapping, int domain_id, const std::set<int>& taken = {},
                           const std::string& shm_dir = "/dev/shm", const std::string& segment_prefix = "fastrtps",
                           int max_participant_id = 119);

}  // namespace transport
}  // namespace terrain
