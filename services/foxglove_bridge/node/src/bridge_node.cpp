#include "terrain/foxglove_bridge_node/bridge_node.h"

#include <chrono>
#include <stdexcept>

#include "terrain/core/logging.h"
#include "terrain/core/resources.h"
#include "terrain/foxglove_wire/wire_views.h"
#include "terrain/grid_node/conversions.h"
#include "terrain/mcap/idl_schema.h"
#include "terrain/recorder/topic_filter.h"

namespace terrain {
namespace foxglove_bridge_node {
namespace {

namespace fb = foxglove_bridge;
using foxglove_wire::PlanStatusName;
using foxglove_wire::ToIsometry;
using foxglove_wire::ToPlanView;

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

fb::BridgeOptions ToBridgeOptions(const foxglove_bridge::FoxgloveBridgeOptions& o) {
  fb::BridgeOptions b;
  b.server.address = o.server().address();
  b.server.port = static_cast<uint16_t>(o.server().port());
  b.server.queue_byte_limit = static_cast<size_t>(o.server().queue_byte_limit());
  b.server.in_flight_byte_limit = static_cast<size_t>(o.server().in_flight_byte_limit());
  b.server.reliable_byte_limit = static_cast<size_t>(o.server().reliable_byte_limit());
  b.server.max_incoming_message_bytes =
      static_cast<size_t>(o.server().max_incoming_message_bytes());
  b.server.max_clients = static_cast<size_t>(o.server().max_clients());
  b.server.name = o.server().name();
  if (o.server().operator_page()) {
    b.server.http_root =
        o.server().http_root().empty() ? ResourcePath("foxglove_www") : o.server().http_root();
  }
  b.camera_enabled = o.camera().enabled();
  b.camera_max_rate_hz = o.camera().max_rate_hz();
  b.camera_scale = o.camera().scale();
  b.coarse_enabled = o.coarse_grid().enabled();
  b.coarse_max_rate_hz = o.coarse_grid().max_rate_hz();
  b.coarse_factor = o.coarse_grid().coarse_factor();
  b.goal_topic = o.goals().goal_topic();
  b.cancel_topic = o.goals().cancel_topic();
  b.full_plan = o.goals().full_plan();
  b.time_limit_s = o.goals().time_limit_s();
  b.map_margin_m = o.goals().map_margin_m();
  return b;
}

std::vector<transport::TopicInfo> SelectRawTopics(const std::string& spec) {
  std::vector<transport::TopicInfo> selected;
  if (spec.empty()) return selected;
  const recorder::TopicFilter filter(spec);
  std::vector<std::string> names;
  for (const auto& t : transport::AllTopics()) {
    names.push_back(t.name);
    if (filter.Matches(t.name)) selected.push_back(t);
  }
  const auto unmatched = filter.Unmatched(names);
  if (!unmatched.empty()) {
    throw std::invalid_argument("raw_topics: '" + unmatched.front() +
                                "' matches none of the system's topics (see `terrain topics`)");
  }
  return selected;
}

BridgeNode::BridgeNode(transport::Participant& participant, transport::Participant* raw,
                       const foxglove_bridge::FoxgloveBridgeOptions& options,
                       service::ServiceStatus& status)
    : status_(status) {
  const auto raw_topics = SelectRawTopics(options.raw_topics());
  if (!raw_topics.empty() && raw == nullptr) {
    throw std::invalid_argument("raw topics selected but no raw participant given");
  }
  requests_ = std::make_unique<transport::Publisher<msg::plan::PlanRequest>>(
      participant, transport::topics::kPlanRequest);
  cancels_ = std::make_unique<transport::Publisher<msg::plan::PlanCancel>>(
      participant, transport::topics::kPlanCancel);
  core_ = std::make_unique<fb::BridgeCore>(
      ToBridgeOptions(options), [this](const fb::GoalRequest& r) { SendRequest(r); },
      [this](const std::string& id) { SendCancel(id); });
  for (const auto& t : raw_topics) {
    const fb::ChannelId channel =
        core_->AddRawChannel(t.name, t.type_name, mcap::OmgIdlSchemaFor(t.type_name));
    fb::BridgeCore* core = core_.get();
    raw_.push_back(std::make_unique<transport::RawSubscriber>(
        *raw, t.name, t.type_name, t.qos_profile,
        [core, channel](const transport::RawSample& s, const transport::SampleMeta&) {
          core->PublishRaw(channel, s.payload);
        }));
  }
  fb::BridgeCore* core = core_.get();
  tiles_ = std::make_unique<transport::Subscriber<msg::grid::GridTile>>(
      participant, transport::topics::kGridTiles,
      [core](const msg::grid::GridTile& m, const transport::SampleMeta&) {
        core->OnTile(grid_node::FromMessage(m), m.header().stamp_ns());
      });
  plans_ = std::make_unique<transport::Subscriber<msg::plan::PlanResult>>(
      participant, transport::topics::kPlanResult,
      [core](const msg::plan::PlanResult& m, const transport::SampleMeta&) {
        core->OnPlan(ToPlanView(m), m.header().stamp_ns());
      });
  progress_ = std::make_unique<transport::Subscriber<msg::plan::PlanProgress>>(
      participant, transport::topics::kPlanProgress,
      [core](const msg::plan::PlanProgress& m, const transport::SampleMeta&) {
        fb::PlanProgressView v;
        v.request_id = m.request_id().to_string();
        v.status = PlanStatusName(m.status());
        v.iterations = m.iterations();
        v.distance_covered_m = m.distance_covered_m();
        v.distance_total_m = m.distance_total_m();
        core->OnPlanProgress(v, m.header().stamp_ns());
      });
  poses_ = std::make_unique<transport::Subscriber<msg::slam::CameraPose>>(
      participant, transport::topics::kCameraPose,
      [core](const msg::slam::CameraPose& m, const transport::SampleMeta&) {
        core->OnCameraPose(ToIsometry(m.camera_to_map()), m.state() == msg::slam::TRACKING,
                           m.header().stamp_ns());
      });
  if (options.camera().enabled()) {
    frames_ = std::make_unique<transport::Subscriber<msg::sensor::RgbdFrame>>(
        participant, transport::topics::kFrames,
        [core](const msg::sensor::RgbdFrame& m, const transport::SampleMeta&) {
          if (!core->WantFrame()) return;
          core->OnFrame(m.intrinsics().width(), m.intrinsics().height(), m.rgb(),
                        m.header().stamp_ns());
        });
  }
  heartbeats_ = std::make_unique<transport::Subscriber<msg::system::Heartbeat>>(
      participant, transport::topics::kHeartbeat,
      [core](const msg::system::Heartbeat& m, const transport::SampleMeta&) {
        core->OnHeartbeat(foxglove_wire::ToHeartbeatView(m), m.header().stamp_ns());
      });
  core_->Start();
}

BridgeNode::~BridgeNode() { Shutdown(); }

void BridgeNode::Shutdown() {
  // Subscriptions first: no callback reaches the core after this.
  tiles_.reset();
  plans_.reset();
  progress_.reset();
  poses_.reset();
  frames_.reset();
  heartbeats_.reset();
  raw_.clear();
  if (core_) core_->Stop();
}

void BridgeNode::SendRequest(const fb::GoalRequest& r) {
  msg::plan::PlanRequest m;
  m.header().stamp_ns(NowNs());
  m.header().frame_id("map");
  m.header().sequence_number(request_sequence_++);
  m.request_id(r.request_id);
  m.start().x(r.start_x);
  m.start().y(r.start_y);
  m.start().yaw(r.start_yaw);
  m.goal().x(r.goal_x);
  m.goal().y(r.goal_y);
  m.goal().yaw(r.goal_yaw);
  m.options().geometric_only(false);
  m.options().full_plan(r.full_plan);
  m.options().time_limit_s(r.time_limit_s);
  m.options().gait(msg::plan::GAIT_AUTO);
  m.options().replan(msg::plan::REPLAN_NEVER);
  requests_->Write(m);
  status_.CountWork();
}

void BridgeNode::SendCancel(const std::string& request_id) {
  msg::plan::PlanCancel m;
  m.header().stamp_ns(NowNs());
  m.header().frame_id("map");
  m.request_id(request_id);
  cancels_->Write(m);
}

void BridgeNode::UpdateStatus() {
  const fb::BridgeStats s = core_->stats();
  status_.Set("clients", s.server.clients);
  status_.Set("clients_total", s.server.clients_total);
  status_.Set("messages_sent", s.server.messages_sent);
  status_.Set("bytes_sent", s.server.bytes_sent);
  status_.Set("messages_dropped", s.server.messages_dropped);
  status_.Set("clients_disconnected", s.server.clients_disconnected);
  status_.Set("client_errors", s.server.client_errors);
  status_.Set("clients_refused", s.server.clients_refused);
  status_.Set("catch_up_messages", s.server.catch_up_messages);
  status_.Set("tiles", s.tiles);
  status_.Set("plans", s.plans);
  status_.Set("images", s.images);
  status_.Set("goals_sent", s.goals_sent);
  status_.Set("goals_rejected", s.goals_rejected);
  status_.Set("cancels_sent", s.cancels_sent);
  status_.Set("bad_samples", s.bad_samples);
  status_.Set("coarse_grids", s.coarse_grids);
}

}  // namespace foxglove_bridge_node
}  // namespace terrain
