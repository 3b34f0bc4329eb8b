#pragma once
// Seeded random values for every wire type: every field set, so a round trip that drops or
// garbles any field is caught by operator==.
#include <cstdint>
#include <random>

#include <terrain_idl/terrain_blocks.h>
#include <terrain_idl/terrain_common.h>
#include <terrain_idl/terrain_grid.h>
#include <terrain_idl/terrain_plan.h>
#include <terrain_idl/terrain_sensor.h>
#include <terrain_idl/terrain_slam.h>
#include <terrain_idl/terrain_system.h>

namespace terrain {
namespace testing {

using Rng = std::mt19937_64;

void Fill(msg::common::Header* v, Rng& rng);
void Fill(msg::common::Pose3* v, Rng& rng);
void Fill(msg::sensor::RgbdFrame* v, Rng& rng, uint32_t width = 64, uint32_t height = 48);
void Fill(msg::slam::CameraPose* v, Rng& rng);
void Fill(msg::blocks::BlockFeatureBatch* v, Rng& rng, size_t blocks = 5);
void Fill(msg::blocks::BlockLabelBatch* v, Rng& rng, size_t blocks = 5);
void Fill(msg::blocks::VoxelColumns* v, Rng& rng);
void Fill(msg::grid::GridTile* v, Rng& rng, uint32_t size = 16);
void Fill(msg::grid::GridQueryRequest* v, Rng& rng);
void Fill(msg::grid::GridQueryReply* v, Rng& rng);
void Fill(msg::plan::PlanRequest* v, Rng& rng);
void Fill(msg::plan::PlanCancel* v, Rng& rng);
void Fill(msg::plan::PlanResult* v, Rng& rng, size_t states = 4);
void Fill(msg::plan::PlanProgress* v, Rng& rng);
void Fill(msg::system::Heartbeat* v, Rng& rng);

}  // namespace testing
}  // namespace terrain
