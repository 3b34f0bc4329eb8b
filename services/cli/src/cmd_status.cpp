// terrain status: lists the service instances running across the DDS domain, from their
// heartbeats (state, work rate, queue depth, last error).
#include <chrono>
#include <iomanip>
#include <iostream>
#include <map>
#include <mutex>
#include <thread>

#include <nlohmann/json.hpp>

#include "subcommands.h"
#include "terrain/core/command_line.h"
#include "terrain/service/service_status.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace cli {

int RunStatus(int argc, const char* const* argv) {
  CommandLine cli(argv[0], "Lists the services running on the DDS domain (from their heartbeats).");
  cli.AddOption("domain", "ID", "DDS domain id (default: TERRAIN_DDS_DOMAIN or 0)");
  cli.AddOption("wait", "S", "how long to listen for heartbeats [s]", "2.5");
  cli.AddFlag("json", "print a JSON array of the heartbeats (with every counter) instead of the table");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  transport::TransportOptions options = transport::WithEnvironmentOverrides({});
  if (cli.Has("domain")) options.set_domain_id(static_cast<int>(cli.GetInt("domain")));
  transport::Participant participant(options);
  std::mutex mutex;
  std::map<uint64_t, terrain::msg::system::Heartbeat> latest;
  transport::Subscriber<terrain::msg::system::Heartbeat> heartbeats(
      participant, transport::topics::kHeartbeat,
      [&](const terrain::msg::system::Heartbeat& h, const transport::SampleMeta&) {
        std::lock_guard<std::mutex> lock(mutex);
        latest[h.instance_id()] = h;
      });
  std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(cli.GetDouble("wait") * 1000)));
  std::lock_guard<std::mutex> lock(mutex);
  if (cli.Flag("json")) {
    nlohmann::ordered_json all = nlohmann::ordered_json::array();
    for (const auto& [id, h] : latest) {
      nlohmann::ordered_json counters = nlohmann::ordered_json::object();
      for (const auto& c : h.counters()) counters[c.name()] = c.value();
      all.push_back({{"service", h.service()}, {"host", h.host()}, {"pid", h.pid()},
                     {"state", service::ServiceStateName(h.state())}, {"rate_hz", h.rate_hz()},
                     {"queue_depth", h.queue_depth()}, {"uptime_s", h.uptime_s()},
                     {"last_error", h.last_error()}, {"counters", counters}});
    }
    // Names and errors come from other participants' heartbeats: bad UTF-8 is replaced.
    std::cout << all.dump(2, ' ', false, nlohmann::json::error_handler_t::replace) << "\n";
    return 0;
  }
  std::cout << std::left << std::setw(22) << "SERVICE" << std::setw(16) << "HOST" << std::setw(8)
            << "PID" << std::setw(10) << "STATE" << std::setw(10) << "RATE/s" << std::setw(7)
            << "QUEUE" << std::setw(10) << "UPTIME" << "LAST ERROR\n";
  for (const auto& [id, h] : latest) {
    std::cout << std::left << std::setw(22) << h.service() << std::setw(16) << h.host()
              << std::setw(8) << h.pid() << std::setw(10) << service::ServiceStateName(h.state()) << std::setw(10)
              << std::fixed << std::setprecision(1) << h.rate_hz() << std::setw(7)
              << h.queue_depth() << std::setw(10) << std::setprecision(0) << h.uptime_s()
              << h.last_error() << "\n";
  }
  std::cout << latest.size() << " service instance(s) on domain " << participant.domain_id() << "\n";
  return 0;
}

}  // namespace cli
}  // namespace terrain
