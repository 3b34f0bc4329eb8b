// bench_label_loss: where a grid's cell labels lose against its block labels.
//   bench_label_loss --map MAPDIR --truth DATASET/gt [--octree-config FILE] [--max-height M] [--cut M]
// For every ground-truth cell the grid observes, the top admissible voxel of its column (the
// grid's rule: ExtractColumns of the map, elevation <= ground plane + max height) and that
// voxel's block are found, and a wrong cell label is put in the first matching category:
//   unlabelled  the voxel has no label (255)
//   canopy      the true surface is more than --cut above the voxel (a canopy or overhang the
//               grid, cut at the robot's height, shows the ground under)
//   block_wrong the block's label differs from the block's ground-truth majority (blocks.pb)
//   block_gt?   the block has no ground-truth majority
//   border      the block's label is its majority, the cell's class is another
// "oracle" is the agreement every cell would have with its block's ground-truth majority.
// MAPDIR: a `terrain map` directory, labelled by `terrain classify` (or its ground-truth labels).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

#include "terrain/config/options_file.h"
#include "terrain/octree/map_files.h"
#include "terrain/octree/semantic_map.h"
#include "terrain/raster/raster.h"

namespace {

int FloorDiv(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

uint64_t ColumnKey(int x, int y) { return (uint64_t(uint32_t(x)) << 32) | uint32_t(y); }

}  // namespace

int main(int argc, char** argv) {
  std::string map_dir, truth_dir, config;
  double max_height = 0.45, cut = 0.15;  // [m]
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--map") map_dir = argv[i + 1];
    else if (a == "--truth") truth_dir = argv[i + 1];
    else if (a == "--octree-config") config = argv[i + 1];
    else if (a == "--max-height") max_height = std::atof(argv[i + 1]);
    else if (a == "--cut") cut = std::atof(argv[i + 1]);
  }
  if (map_dir.empty() || truth_dir.empty()) {
    std::fprintf(stderr, "usage: %s --map MAPDIR --truth DATASET/gt [--octree-config FILE] [--max-height M] [--cut M]\n",
                 argv[0]);
    return 2;
  }
  using namespace terrain;
  octree::OctreeOptions options;
  if (!config.empty()) config::LoadTextFile(config, &options);
  const std::unique_ptr<octree::SemanticMap> map = octree::RestoreMapDirectory(map_dir, options);
  const octree::BlockFile blocks = octree::ReadMapBlocks(map_dir);
  std::map<octree::BlockKey, uint8_t> truth_block;
  for (const auto& b : blocks.blocks) truth_block[b.key] = b.ground_truth_label;
  const raster::RasterGrid truth = raster::ReadRaster(truth_dir);
  const double res = map->resolution();
  const int bs = map->options().block_size_voxels();
  const octree::Plane plane = map->ground_plane().value_or(octree::Plane{});
  struct Voxel {
    int z;
    uint8_t label;
    float elevation;
  };
  std::unordered_map<uint64_t, std::vector<Voxel>> columns;
  for (const octree::RegionKey& r : map->AllRegions()) {
    const octree::VoxelColumns c = map->ExtractColumns(r);
    for (uint32_t cy = 0; cy < c.size_y; ++cy) {
      for (uint32_t cx = 0; cx < c.size_x; ++cx) {
        const size_t col = size_t(cy) * c.size_x + cx;
        if (c.column_start[col] == c.column_start[col + 1]) continue;
        auto& v = columns[ColumnKey(c.origin_key_x + int(cx), c.origin_key_y + int(cy))];
        for (uint32_t k = c.column_start[col]; k < c.column_start[col + 1]; ++k) {
          v.push_back(Voxel{c.z_index[k], c.labels[k], c.elevations[k]});
        }
      }
    }
  }
  for (auto& kv : columns) {
    std::sort(kv.second.begin(), kv.second.end(), [](const Voxel& a, const Voxel& b) { return a.z < b.z; });
  }
  enum { kCorrect, kUnlabelled, kCanopy, kBlockWrong, kBlockTruthUnknown, kBorder, kCategories };
  const char* names[kCategories] = {"correct", "unlabelled", "canopy", "block_wrong", "block_gt?", "border"};
  std::map<int, std::array<size_t, kCategories>> tally;
  std::map<int, std::array<size_t, 2>> oracle;  // cells with a block majority, cells it matches
  for (int row = 0; row < truth.height; ++row) {
    for (int col = 0; col < truth.width; ++col) {
      const raster::Cell tc{row, col};
      const float th = truth.HeightAt(tc);
      const int tl = truth.ClassAt(tc);
      if (std::isnan(th) || tl == 255) continue;
      const int ix = int(std::floor(truth.CentreX(col) / res)), iy = int(std::floor(truth.CentreY(row) / res));
      const auto it = columns.find(ColumnKey(ix, iy));
      if (it == columns.end()) continue;
      const double ground = (plane.offset - plane.normal.x() * ((ix + 0.5) * res) -
                             plane.normal.y() * ((iy + 0.5) * res)) / plane.normal.z();
      const Voxel* top = nullptr;
      for (size_t k = it->second.size(); k-- > 0;) {
        if (it->second[k].elevation <= ground + max_height) {
          top = &it->second[k];
          break;
        }
      }
      if (top == nullptr) continue;
      const octree::BlockKey block{FloorDiv(ix, bs), FloorDiv(iy, bs), FloorDiv(top->z, bs)};
      const auto tb = truth_block.find(block);
      const uint8_t majority = tb != truth_block.end() ? tb->second : uint8_t{255};
      if (majority != 255) {
        ++oracle[tl][0];
        oracle[tl][1] += majority == tl;
      }
      auto& t = tally[tl];
      if (top->label == tl) ++t[kCorrect];
      else if (top->label == 255) ++t[kUnlabelled];
      else if (th - top->elevation > cut) ++t[kCanopy];
      else if (majority == 255) ++t[kBlockTruthUnknown];
      else if (top->label != majority) ++t[kBlockWrong];
      else ++t[kBorder];
    }
  }
  std::printf("%-10s %8s %8s %8s", "class", "cells", "agree", "oracle");
  for (int c = 1; c < kCategories; ++c) std::printf(" %11s", names[c]);
  std::printf("\n");
  size_t all = 0, agree = 0, same = 0, agree_same = 0, or_n = 0, or_ok = 0;
  for (const auto& [cls, t] : tally) {
    size_t n = 0;
    for (size_t v : t) n += v;
    const size_t labelled = n - t[kUnlabelled];
    all += labelled;
    agree += t[kCorrect];
    same += labelled - t[kCanopy];
    agree_same += t[kCorrect];
    or_n += oracle[cls][0];
    or_ok += oracle[cls][1];
    const std::string name = cls < int(blocks.class_names.size()) ? blocks.class_names[size_t(cls)] : std::to_string(cls);
    std::printf("%-10s %8zu %7.1f%% %7.1f%%", name.c_str(), n, 100.0 * t[kCorrect] / std::max<size_t>(1, labelled),
                100.0 * oracle[cls][1] / std::max<size_t>(1, oracle[cls][0]));
    for (int c = 1; c < kCategories; ++c) std::printf(" %10.1f%%", 100.0 * t[c] / n);
    std::printf("\n");
  }
  std::printf("all: %.2f %% of %zu labelled cells agree, %.2f %% without the canopy cells; oracle %.2f %%\n",
              100.0 * agree / std::max<size_t>(1, all), all, 100.0 * agree_same / std::max<size_t>(1, same),
              100.0 * or_ok / std::max<size_t>(1, or_n));
  return 0;
}
