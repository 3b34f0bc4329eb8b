#pragma once
// The samples terrain-recorder-peer publishes in `publish` mode, round by round; the recorder
// tests regenerate them with the same seed to know what the recording must hold.
#include "terrain/testing/random_samples.h"

namespace terrain {
namespace testing {

// The samples of round `i` of `publish` (also used by the tests to know what to expect).
struct Round {
  msg::sensor::RgbdFrame frame;
  msg::slam::CameraPose pose;
  msg::blocks::BlockFeatureBatch features;
  msg::grid::GridTile tile;
};

inline Round MakeRound(Rng& rng, uint64_t i) {
  Round r;
  Fill(&r.frame, rng, 32, 24);
  Fill(&r.pose, rng);
  Fill(&r.features, rng, 3);
  Fill(&r.tile, rng, 8);
  r.frame.header().sequence_number(i);
  r.frame.frame_index(i);
  r.pose.header().sequence_number(i);
  r.pose.frame_index(i);
  r.features.header().sequence_number(i);
  r.features.region().x(static_cast<int32_t>(i));
  r.tile.header().sequence_number(i);
  r.tile.key().x(static_cast<int32_t>(i));
  return r;
}

}  // namespace testing
}  // namespace terrain
