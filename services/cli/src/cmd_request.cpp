// terrain request: sends a plan request to terrain-planner over DDS, reports its progress and
// writes the JSON plan of the result. With --replan the planner keeps the request open and
// answers again (next revision) when the map changes; --wait-for-ok waits for an answer with a
// path, and the watch ends when the command does unless --keep-watching.
#include <chrono>
#include <fstream>
#include <iostream>
#include <mutex>
#include <optional>
#include <sstream>
#include <thread>

#include "services/planner/planner_service_options.pb.h"
#include "pose_argument.h"
#include "subcommands.h"
#include "terrain/classes/catalogue.h"
#include "terrain/config/options_file.h"
#include "terrain/core/command_line.h"
#include "terrain/core/logging.h"
#include "terrain/core/shutdown.h"
#include "terrain/planner_node/conversions.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace cli {
namespace {

msg::plan::ReplanTrigger ParseReplan(const std::string& text) {
  if (text == "never") return msg::plan::REPLAN_NEVER;
  if (text == "path") return msg::plan::REPLAN_ON_PATH;
  if (text == "area") return msg::plan::REPLAN_ON_AREA;
  throw std::invalid_argument("--replan must be never, path or area, not '" + text + "'");
}

void SendCancel(transport::Participant& participant, const std::string& id) {
  msg::plan::PlanCancel cancel;
  cancel.request_id(id);
  transport::Publisher<msg::plan::PlanCancel> cancels(participant, transport::topics::kPlanCancel);
  cancels.WaitForSubscribers(1, std::chrono::seconds(2));
  cancels.Write(cancel);
  cancels.WaitForAcknowledgments(std::chrono::seconds(2));
}

msg::common::Pose2 ParsePose2(const std::string& option, const std::string& text) {
  const std::array<double, 3> v = ParsePoseArgument(option, text);
  msg::common::Pose2 p;
  p.x(v[0]);
  p.y(v[1]);
  p.yaw(v[2]);
  return p;
}

}  // namespace

int RunRequest(int argc, const char* const* argv) {
  CommandLine cli(argv[0], "Sends a plan request to terrain-planner (terrain/plan_request) and writes the "
                           "JSON plan of its result (terrain/plan_result).");
  cli.AddOption("id", "ID", "request id (at most 11 characters)", "cli");
  cli.AddOption("start", "X,Y,YAW", "start pose [m, m, rad]");
  cli.AddOption("goal", "X,Y,YAW", "goal pose [m, m, rad]");
  cli.AddOption("weights", "FILE", "class policy (terrain.planner.ClassPolicy) whose weights override the planner's");
  cli.AddFlag("geometric-only", "geometry only, no class in cost, rejection or gait (method B; the planner's "
                                 "astar.semantic_rejection decides about label rejection)");
  cli.AddFlag("coarse-only", "A* corridor only");
  cli.AddOption("time-limit", "S", "planner time limit [s] (0 = planner default)", "0");
  cli.AddOption("timeout", "S", "how long to wait for the result [s]", "300");
  cli.AddOption("catalogue", "NAME", "class catalogue of the map", "outdoor");
  cli.AddOption("domain", "ID", "DDS domain id (default: TERRAIN_DDS_DOMAIN or 0)");
  cli.AddOption("out", "FILE", "JSON plan (default: standard output)");
  cli.AddOption("replan", "MODE",
                "never; path: the planner plans again when grid tiles along the answered path (without "
                "a path: anywhere) change; area: when any tile changes",
                "never");
  cli.AddFlag("wait-for-ok", "with --replan: wait through re-plans until an answer has a path (or --timeout)");
  cli.AddFlag("keep-watching", "with --replan: leave the planner's watch open when this command ends "
                               "(end it later with PlanCancel)");
  if (!cli.Parse(argc, argv)) return cli.exit_code();
  const std::string id = cli.Get("id");
  if (id.empty() || id.size() > 11) throw std::invalid_argument("--id must have 1 to 11 characters");
  const auto& catalogue = classes::Catalogue::ByName(cli.Get("catalogue"));
  msg::plan::PlanRequest request;
  request.header().stamp_ns(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                std::chrono::system_clock::now().time_since_epoch()).count());
  request.header().frame_id("map");
  request.request_id(id);
  request.start(ParsePose2("start", cli.Get("start")));
  request.goal(ParsePose2("goal", cli.Get("goal")));
  if (cli.Has("weights")) {
    planner::ClassPolicy policy;
    config::LoadTextFile(cli.Get("weights"), &policy);
    for (const auto& w : policy.weights()) {
      msg::plan::ClassWeight cw;
      cw.class_id(catalogue.IdOf(w.name()));
      cw.weight(w.weight());
      request.class_weights().push_back(cw);
    }
  }
  request.options().geometric_only(cli.Flag("geometric-only"));
  request.options().full_plan(!cli.Flag("coarse-only"));
  request.options().time_limit_s(cli.GetDouble("time-limit"));
  request.options().gait(msg::plan::GAIT_AUTO);
  request.options().replan(ParseReplan(cli.Get("replan")));
  const bool watching = request.options().replan() != msg::plan::REPLAN_NEVER;
  if (!watching && (cli.Flag("wait-for-ok") || cli.Flag("keep-watching"))) {
    throw std::invalid_argument("--wait-for-ok and --keep-watching need --replan path or area");
  }
  const bool wait_for_ok = cli.Flag("wait-for-ok");

  InstallShutdownHandler();
  transport::TransportOptions options = transport::WithEnvironmentOverrides({});
  if (cli.Has("domain")) options.set_domain_id(static_cast<int>(cli.GetInt("domain")));
  transport::Participant participant(options);
  std::mutex mutex;
  std::optional<msg::plan::PlanResult> result;
  transport::Subscriber<msg::plan::PlanResult> results(
      participant, transport::topics::kPlanResult, [&](const msg::plan::PlanResult& r, const transport::SampleMeta&) {
        if (r.request_id().to_string() != id) return;
        std::lock_guard<std::mutex> lock(mutex);
        result = r;
      });
  transport::Subscriber<msg::plan::PlanProgress> progress(
      participant, transport::topics::kPlanProgress, [&](const msg::plan::PlanProgress& p, const transport::SampleMeta&) {
        if (p.request_id().to_string() != id) return;
        log::Info("request") << id << ": " << p.distance_covered_m() << " / " << p.distance_total_m()
                             << " m planned, " << p.iterations() << " RRT iterations";
      });
  transport::Publisher<msg::plan::PlanRequest> requests(participant, transport::topics::kPlanRequest);
  if (!requests.WaitForSubscribers(1, std::chrono::seconds(30))) {
    std::cerr << "terrain request: no terrain-planner on domain " << participant.domain_id() << "\n";
    return 4;
  }
  requests.Write(request);
  log::Info("request") << "sent " << id;
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(cli.GetDouble("timeout") * 1000));
  std::optional<uint32_t> seen_revision;
  std::optional<msg::plan::PlanResult> chosen;  // the answer written (a copy: re-plans may follow)
  for (;;) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      if (result && (!seen_revision || result->revision() != *seen_revision)) {
        seen_revision = result->revision();
        const bool ok = result->status() == msg::plan::PLAN_OK;
        if (watching) {
          log::Info("request") << id << ": answer revision " << result->revision() << ": "
                               << planner::PlanStatusName(planner_node::FromWire(result->status()))
                               << (ok || !wait_for_ok ? "" : "; waiting for the planner to re-plan");
        }
        chosen = *result;
        if (ok || !wait_for_ok) break;
      }
    }
    if (ShutdownRequested()) {
      SendCancel(participant, id);
      std::cerr << "terrain request: cancelled " << id << "\n";
      return 130;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      std::cerr << "terrain request: no " << (seen_revision ? "answer with a path" : "result") << " for " << id
                << " within " << cli.Get("timeout") << " s\n";
      if (!seen_revision) return 5;
      break;  // the last answer (no path) is written; the watch ends below
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (watching && !cli.Flag("keep-watching")) SendCancel(participant, id);
  planner::PlanReport report = planner_node::FromMessage(*chosen, catalogue.size());
  report.start = {request.start().x(), request.start().y(), request.start().yaw()};
  report.goal = {request.goal().x(), request.goal().y(), request.goal().yaw()};
  report.geometric_only = request.options().geometric_only();
  report.coarse_length_m = 0;
  const std::string json = planner::PlanToJson(report, catalogue);
  if (cli.Has("out")) {
    std::ofstream out(cli.Get("out"));
    out << json;
    if (!out) throw std::runtime_error("cannot write " + cli.Get("out"));
  } else {
    std::cout << json;
  }
  log::Info("request") << id << ": " << planner::PlanStatusName(report.status) << ", " << report.statistics.length_m
                       << " m, planned in " << report.planning_time_s << " s by planner replica "
                       << chosen->replica_index() << (watching ? ", revision " + std::to_string(chosen->revision()) : "")
                       << (report.message.empty() ? "" : ": ")
                       << report.message;
  return report.status == planner::PlanStatus::kOk ? 0 : 3;
}

}  // namespace cli
}  // namespace terrain
