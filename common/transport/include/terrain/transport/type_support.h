#pragma once
// Maps each IDL type to its fastddsgen-generated TopicDataType.
#include <terrain_idl/terrain_blocksPubSubTypes.h>
#include <terrain_idl/terrain_commonPubSubTypes.h>
#include <terrain_idl/terrain_gridPubSubTypes.h>
#include <terrain_idl/terrain_planPubSubTypes.h>
#include <terrain_idl/terrain_sensorPubSubTypes.h>
#include <terrain_idl/terrain_slamPubSubTypes.h>
#include <terrain_idl/terrain_systemPubSubTypes.h>

namespace terrain {
namespace transport {

template <typename T>
struct DdsType;  // specialised below for every wire type

#define TERRAIN_DDS_TYPE(Type)             \
  template <>                              \
  struct DdsType<Type> {                   \
    using PubSubType = Type##PubSubType;   \
  };

TERRAIN_DDS_TYPE(terrain::sensor::RgbdFrame)
TERRAIN_DDS_TYPE(terrain::slam::CameraPose)
TERRAIN_DDS_TYPE(terrain::blocks::BlockFeatureBatch)
TERRAIN_DDS_TYPE(terrain::blocks::BlockLabelBatch)
TERRAIN_DDS_TYPE(terrain::blocks::VoxelColumns)
TERRAIN_DDS_TYPE(terrain::grid::GridTile)
TERRAIN_DDS_TYPE(terrain::grid::GridQueryRequest)
TERRAIN_DDS_TYPE(terrain::grid::GridQueryReply)
TERRAIN_DDS_TYPE(terrain::plan::PlanRequest)
TERRAIN_DDS_TYPE(terrain::plan::PlanCancel)
TERRAIN_DDS_TYPE(terrain::plan::PlanResult)
TERRAIN_DDS_TYPE(terrain::plan::PlanProgress)
TERRAIN_DDS_TYPE(terrain::system::Heartbeat)

#undef TERRAIN_DDS_TYPE

}  // namespace transport
}  // namespace terrain
