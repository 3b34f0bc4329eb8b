// terrain-discovery-server: a Fast DDS Discovery Server (SERVER participant) for the
// robot + workstation split, so no multicast is needed. Use it instead of `fastdds discovery`:
// that server does not know our TypeObjects and Fast DDS 2.9 crashes while it matches
// endpoints of types it cannot resolve (eProsima/Fast-DDS#2184; seen in the system test:
// `fast-discovery-server` died with SIGSEGV within a second of the first clients).
// Clients: every participant with ROS_DISCOVERY_SERVER=IP:PORT (Fast DDS turns participants with
// simple discovery into clients of the listed servers; the position in the list is the id).
//   terrain-discovery-server --listen IP [--port 11811] [--id 0] [--domain N]
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>

#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/core/shutdown.h"
#include "terrain/transport/type_objects.h"

int main(int argc, char** argv) {
  namespace dds = eprosima::fastdds::dds;
  namespace rtps = eprosima::fastrtps::rtps;
  terrain::CommandLine cli("terrain-discovery-server",
                           "Fast DDS Discovery Server with the terrain types registered (replaces "
                           "`fastdds discovery`, which crashes on them).");
  cli.AddOption("listen", "IP", "IPv4 address the server listens on (the workstation's)");
  cli.AddOption("port", "PORT", "UDP port", "11811");
  cli.AddOption("id", "N", "server id 0..255 (its position in ROS_DISCOVERY_SERVER)", "0");
  cli.AddOption("domain", "ID", "DDS domain id (default: TERRAIN_DDS_DOMAIN or 0)");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  if (!cli.Has("listen")) {
    std::cerr << "terrain-discovery-server: give --listen IP\n" << cli.Usage();
    return 2;
  }
  int port = 0, id = 0, domain = 0;
  try {
    port = std::stoi(cli.Get("port"));
    id = std::stoi(cli.Get("id"));
    if (cli.Has("domain")) {
      domain = std::stoi(cli.Get("domain"));
    } else if (const char* env = std::getenv("TERRAIN_DDS_DOMAIN"); env != nullptr && *env != '\0') {
      domain = std::stoi(env);
    }
  } catch (const std::exception&) {
    std::cerr << "terrain-discovery-server: --port, --id and --domain take whole numbers\n";
    return 2;
  }
  if (port < 1 || port > 65535 || id < 0 || id > 255 || domain < 0 || domain > 232) {
    std::cerr << "terrain-discovery-server: port 1..65535, id 0..255, domain 0..232\n";
    return 2;
  }
  rtps::Locator_t locator;
  if (!rtps::IPLocator::isIPv4(cli.Get("listen")) || !rtps::IPLocator::setIPv4(locator, cli.Get("listen"))) {
    std::cerr << "terrain-discovery-server: --listen " << cli.Get("listen") << " is not an IPv4 address\n";
    return 2;
  }
  locator.port = static_cast<uint32_t>(port);
  terrain::InstallShutdownHandler();
  terrain::transport::RegisterAllTypeObjects();

  dds::DomainParticipantQos qos;
  qos.name("terrain-discovery-server");
  qos.wire_protocol().builtin.discovery_config.discoveryProtocol = rtps::DiscoveryProtocol_t::SERVER;
  rtps::get_server_client_default_guidPrefix(id, qos.wire_protocol().prefix);
  qos.wire_protocol().builtin.metatrafficUnicastLocatorList.push_back(locator);
  // UDP only, RTPS messages of at most 1400 bytes (as terrain_participant_wifi).
  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  udp->maxMessageSize = 1400;
  qos.transport().use_builtin_transports = false;
  qos.transport().user_transports.push_back(udp);
  // The server must not itself be turned into a client by ROS_DISCOVERY_SERVER.
  unsetenv("ROS_DISCOVERY_SERVER");
  dds::DomainParticipant* participant =
      dds::DomainParticipantFactory::get_instance()->create_participant(static_cast<dds::DomainId_t>(domain), qos);
  if (participant == nullptr) {
    std::cerr << "terrain-discovery-server: cannot create the server participant on " << cli.Get("listen") << ":"
              << port << " (address not on this host, or port in use)\n";
    return 1;
  }
  std::ostringstream prefix;
  prefix << qos.wire_protocol().prefix;
  std::cout << "terrain-discovery-server ready: id " << id << ", " << cli.Get("listen") << ":" << port
            << ", domain " << domain << ", GUID prefix " << prefix.str() << std::endl;
  terrain::log::Info("discovery") << "serving " << cli.Get("listen") << ":" << port;
  while (!terrain::ShutdownRequested()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  dds::DomainParticipantFactory::get_instance()->delete_participant(participant);
  return 0;
}
