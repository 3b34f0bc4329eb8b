// Fuzz target: the dataset index parsers of terrain_dataset (common/dataset/src/reader.cpp).
// Input: the text files of a dataset directory separated by NUL bytes, in this order:
//   rgb.txt \0 depth.txt \0 groundtruth.txt \0 camera.json \0 pose.txt (NYU layout)
// Missing parts are missing files. The TUM index is built (association, pose interpolation,
// camera.json), every entry is read (the images do not exist: DatasetError per frame); with
// a fifth part the NYU layout is indexed over three placeholder frames with that pose.txt.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "fuzz_support.h"
#include "terrain/dataset/reader.h"

namespace {

std::vector<std::string> SplitOnNul(const uint8_t* data, size_t size, size_t max_parts) {
  std::vector<std::string> parts(1);
  for (size_t i = 0; i < size; ++i) {
    if (data[i] == 0 && parts.size() < max_parts) {
      parts.emplace_back();
    } else {
      parts.back().push_back(static_cast<char>(data[i]));
    }
  }
  return parts;
}

void Exercise(terrain::dataset::DatasetReader& reader) {
  for (const auto& e : reader.entries()) {
    if (e.camera_to_world && !e.camera_to_world->matrix().allFinite()) __builtin_trap();
  }
  while (reader.Next()) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  terrain::fuzz::QuietLogging();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace fz = terrain::fuzz;
  namespace ds = terrain::dataset;
  const std::vector<std::string> parts = SplitOnNul(data, size, 5);
  fz::ClearScratchDirectory();
  const char* names[4] = {"tum/rgb.txt", "tum/depth.txt", "tum/groundtruth.txt", "tum/camera.json"};
  std::string dir;
  for (size_t i = 0; i < parts.size() && i < 4; ++i) {
    const std::string path = fz::WriteScratchFile(names[i], parts[i]);
    if (dir.empty()) dir = path.substr(0, path.rfind('/'));
  }
  try {
    ds::DatasetReader reader(dir, ds::DatasetOptions());
    Exercise(reader);
  } catch (const ds::DatasetError&) {
    // Bad input, reported with file and line: the expected outcome.
  }
  if (parts.size() == 5) {
    for (int n = 1; n <= 3; ++n) {
      fz::WriteScratchFile("nyu/color/" + std::to_string(n) + ".png", "");
      fz::WriteScratchFile("nyu/depth/" + std::to_string(n) + ".pgm", "");
    }
    const std::string pose = fz::WriteScratchFile("nyu/pose.txt", parts[4]);
    ds::DatasetOptions options;
    options.set_layout(ds::DatasetOptions::NYU);
    try {
      ds::DatasetReader reader(pose.substr(0, pose.rfind('/')), options);
      Exercise(reader);
    } catch (const ds::DatasetError&) {
    }
  }
  return 0;
}
