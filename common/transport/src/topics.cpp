#include "terrain/transport/topics.h"

namespace terrain {
namespace transport {
namespace {

template <typename T>
TopicInfo Describe(const Topic<T>& topic) {
  typename DdsType<T>::PubSubType type;
  return TopicInfo{topic.name, type.getName(), topic.qos_profile, type.m_isGetKeyDefined};
}

}  // namespace

std::vector<TopicInfo> AllTopics() {
  using namespace topics;  // NOLINT: local to this function
  return {Describe(kFrames),           Describe(kCameraPose),        Describe(kBlockFeatures),
          Describe(kBlockLabels),      Describe(kVoxelColumns),      Describe(kGridTiles),
          Describe(kGridQueryRequest), Describe(kGridQueryReply),    Describe(kPlanRequest),
          Describe(kPlanCancel),       Describe(kPlanResult),        Describe(kPlanProgress),
          Describe(kHeartbeat)};
}

}  // namespace transport
}  // namespace terrain
