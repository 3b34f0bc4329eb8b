#pragma once
// Maps each IDL type to its fastddsgen-generated TopicDataType, wrapped so that decoding a
// malformed sample fails instead of throwing (SafePubSubType).
#include <exception>

#include <fastdds/rtps/common/SerializedPayload.h>
#include <terrain_idl/terrain_blocksPubSubTypes.h>
#include <terrain_idl/terrain_commonPubSubTypes.h>
#include <terrain_idl/terrain_gridPubSubTypes.h>
#include <terrain_idl/terrain_planPubSubTypes.h>
#include <terrain_idl/terrain_sensorPubSubTypes.h>
#include <terrain_idl/terrain_slamPubSubTypes.h>
#include <terrain_idl/terrain_systemPubSubTypes.h>

namespace terrain {
namespace transport {

// The generated type support whose deserialize never throws. The generated code catches only
// fastcdr's NotEnoughMemoryException; a sample with a boolean byte other than 0 / 1 or a bad
// encapsulation makes fastcdr throw BadParamException, which escapes
// DataReader::take_next_sample in Fast DDS's listener thread and terminates the subscribing
// process: one malformed sample from anyone on the network killed any of our services (fuzz
// finding, tests/fuzz/README.md). Such a sample is now refused like a truncated one.
template <typename Generated>
class SafePubSubType : public Generated {
 public:
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      return Generated::deserialize(payload, data);
    } catch (const std::exception&) {
      return false;
    }
  }
};

template <typename T>
struct DdsType;  // specialised below for every wire type

#define TERRAIN_DDS_TYPE(Type)                             \
  template <>                                              \
  struct DdsType<Type> {                                   \
    using PubSubType = SafePubSubType<Type##PubSubType>;   \
  };

TERRAIN_DDS_TYPE(terrain::msg::sensor::RgbdFrame)
TERRAIN_DDS_TYPE(terrain::msg::slam::CameraPose)
TERRAIN_DDS_TYPE(terrain::msg::blocks::BlockFeatureBatch)
TERRAIN_DDS_TYPE(terrain::msg::blocks::BlockLabelBatch)
TERRAIN_DDS_TYPE(terrain::msg::blocks::VoxelColumns)
TERRAIN_DDS_TYPE(terrain::msg::grid::GridTile)
TERRAIN_DDS_TYPE(terrain::msg::grid::GridQueryRequest)
TERRAIN_DDS_TYPE(terrain::msg::grid::GridQueryReply)
TERRAIN_DDS_TYPE(terrain::msg::plan::PlanRequest)
TERRAIN_DDS_TYPE(terrain::msg::plan::PlanCancel)
TERRAIN_DDS_TYPE(terrain::msg::plan::PlanResult)
TERRAIN_DDS_TYPE(terrain::msg::plan::PlanProgress)
TERRAIN_DDS_TYPE(terrain::msg::system::Heartbeat)

#undef TERRAIN_DDS_TYPE

}  // namespace transport
}  // namespace terrain
