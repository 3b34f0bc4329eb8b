#pragma once
// The DDS side of terrain-foxglove-bridge: subscribes the pipeline's topics, converts the wire
// types to the bridge library's plain types (BridgeCore does the Foxglove part), forwards the
// selected raw topics unchanged, and writes the operator's goals as PlanRequest / PlanCancel.
#include <memory>
#include <string>
#include <vector>

#include <terrain_idl/terrain_plan.h>

#include "services/foxglove_bridge/foxglove_bridge_options.pb.h"
#include "terrain/foxglove_bridge/bridge.h"
#include "terrain/service/service_status.h"
#include "terrain/transport/participant.h"
#include "terrain/transport/publisher.h"
#include "terrain/transport/raw_topic.h"
#include "terrain/transport/subscriber.h"

namespace terrain {
namespace foxglove_bridge_node {

// The library's options from the service options (validated ranges come from the .proto).
foxglove_bridge::BridgeOptions ToBridgeOptions(
    const foxglove_bridge::FoxgloveBridgeOptions& options);

// The topics of `spec` (FoxgloveBridgeOptions.raw_topics: "" none, "*" all, else names/globs).
// Throws std::invalid_argument naming a pattern that matches no topic of the system.
std::vector<transport::TopicInfo> SelectRawTopics(const std::string& spec);

// Wire -> library views: terrain/foxglove_wire/wire_views.h (shared with terrain-recorder).

class BridgeNode {
 public:
  // `raw` carries the raw topics (a participant of its own: raw and typed access to one type
  // must not share a participant); it may be null when no raw topic is selected. Starts the
  // WebSocket server. Throws on bad options or when the server cannot listen.
  BridgeNode(transport::Participant& participant, transport::Participant* raw,
             const foxglove_bridge::FoxgloveBridgeOptions& options, service::ServiceStatus& status);
  ~BridgeNode();

  uint16_t port() const { return core_->port(); }
  foxglove_bridge::BridgeCore& core() { return *core_; }
  // Copies the bridge's counters into the heartbeat status.
  void UpdateStatus();
  void Shutdown();

 private:
  void SendRequest(const foxglove_bridge::GoalRequest& request);
  void SendCancel(const std::string& request_id);

  service::ServiceStatus& status_;
  std::unique_ptr<transport::Publisher<msg::plan::PlanRequest>> requests_;
  std::unique_ptr<transport::Publisher<msg::plan::PlanCancel>> cancels_;
  std::unique_ptr<foxglove_bridge::BridgeCore> core_;
  std::vector<std::unique_ptr<transport::RawSubscriber>> raw_;
  std::unique_ptr<transport::Subscriber<msg::grid::GridTile>> tiles_;
  std::unique_ptr<transport::Subscriber<msg::plan::PlanResult>> plans_;
  std::unique_ptr<transport::Subscriber<msg::plan::PlanProgress>> progress_;
  std::unique_ptr<transport::Subscriber<msg::slam::CameraPose>> poses_;
  std::unique_ptr<transport::Subscriber<msg::sensor::RgbdFrame>> frames_;
  std::unique_ptr<transport::Subscriber<msg::system::Heartbeat>> heartbeats_;
  uint64_t request_sequence_ = 0;
};

}  // namespace foxglove_bridge_node
}  // namespace terrain
