// Fuzz target: the grid topics decoded from arbitrary bytes with our subscribers' type support,
// then what the consumers do with them:
//   VoxelColumns     -> terrain-grid: wire -> map_types::VoxelColumns -> GridCore::ApplyColumns (the
//                       ColumnStore's validation and version policy, ElevationGrid update).
//   GridTile         -> the grid client of terrain-planner: TileRaster -> ElevationGrid::ApplyTile.
//   GridQueryRequest -> terrain-grid's GridCore::Answer (box checks, extraction).
//   GridQueryReply   -> a client's FromReply, the region written into a local grid.
// The grid holds a small known patch so that answers and merges have something to work on.
// Input: first byte selects the type (modulo 4 in the order above), the rest is the payload.
#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>

#include <terrain_idl/terrain_blocks.h>
#include <terrain_idl/terrain_grid.h>

#include "fuzz_support.h"
#include "services/grid_server/grid_service_options.pb.h"
#include "terrain/config/options_file.h"
#include "terrain/elevation_grid/elevation_grid.h"
#include "terrain/grid_node/conversions.h"
#include "terrain/grid_server/grid_core.h"
#include "terrain/grid_server/grid_query.h"

namespace {

namespace gn = terrain::grid_node;
namespace gs = terrain::grid_server;

const terrain::grid::GridServiceOptions& Options() {
  static const terrain::grid::GridServiceOptions options = [] {
    auto o = terrain::config::LoadOptions<terrain::grid::GridServiceOptions>(
        terrain::fuzz::SourcePath("deploy/config/grid.pbtxt"));
    o.set_robot_description(terrain::fuzz::SourcePath("deploy/robots/messor2.pbtxt"));
    return o;
  }();
  return options;
}

// 0.3 m x 0.3 m of flat pavement next to the origin.
void AddPatch(terrain::grid::ElevationGrid& grid) {
  for (int32_t y = -10; y < 10; ++y) {
    for (int32_t x = -10; x < 10; ++x) grid.SetCell({x, y}, 0.01f * static_cast<float>(x), 3);
  }
}

void Run(uint8_t selector, const uint8_t* data, size_t size) {
  gs::GridCore core(Options());
  AddPatch(core.grid());
  switch (selector % 4) {
    case 0: {
      terrain::msg::blocks::VoxelColumns m;
      if (!terrain::fuzz::Deserialize(data, size, &m)) return;
      const gs::ColumnsOutcome r = core.ApplyColumns(gn::FromMessage(m));
      if (r.status == gs::ColumnsOutcome::Status::kApplied) (void)core.TakeChangedTiles();
      break;
    }
    case 1: {
      terrain::msg::grid::GridTile m;
      if (!terrain::fuzz::Deserialize(data, size, &m)) return;
      (void)core.grid().ApplyTile(gn::FromMessage(m));
      break;
    }
    case 2: {
      terrain::msg::grid::GridQueryRequest m;
      if (!terrain::fuzz::Deserialize(data, size, &m)) return;
      const gs::GridReply reply = core.Answer(gn::FromMessage(m));
      if (reply.status == gs::QueryStatus::kOk &&
          reply.heights.size() != static_cast<size_t>(reply.size_x) * reply.size_y) {
        __builtin_trap();
      }
      break;
    }
    case 3: {
      terrain::msg::grid::GridQueryReply m;
      if (!terrain::fuzz::Deserialize(data, size, &m)) return;
      const gs::GridReply reply = gn::FromMessage(m);
      if (reply.level != gs::Level::kFine) return;
      try {
        (void)core.grid().WriteRegion(gs::FromReply(reply));
      } catch (const std::invalid_argument&) {
      }
      break;
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  terrain::fuzz::QuietLogging();
  (void)Options();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  Run(data[0], data + 1, size - 1);
  return 0;
}
