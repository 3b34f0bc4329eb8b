#pragma once
// Image codecs of the dataset layouts. Every error is a DatasetError naming the file.
#include <cstdint>
#include <string>
#include <vector>

#include "common/dataset/dataset_options.pb.h"

namespace terrain {
namespace dataset {

struct DepthImage {
  int width = 0;   // [px]
  int height = 0;  // [px]
  std::vector<uint16_t> data;  // raw depth units, row-major
};

struct RgbImage {
  int width = 0;   // [px]
  int height = 0;  // [px]
  std::vector<uint8_t> data;  // rgb8 interleaved
};

struct LabelImage {
  int width = 0;   // [px]
  int height = 0;  // [px]
  std::vector<uint8_t> data;  // class ids
};

// Reads a 16-bit depth image. AUTO picks the codec from the extension (.png / .pgm).
// Wrong bit depth, channel count or a truncated file raise DatasetError.
DepthImage ReadDepth(const std::string& path, DatasetOptions::DepthEncoding encoding);
// 8-bit colour (PNG/JPEG/...), converted to RGB order; grey images are expanded.
RgbImage ReadRgb(const std::string& path);
// 8-bit single-channel label PNG.
LabelImage ReadLabels(const std::string& path);

// Writers (PNG16 / PGM16_BE depth, RGB PNG, 8-bit label PNG). Deterministic bytes.
void WriteDepth(const std::string& path, const DepthImage& image,
                DatasetOptions::DepthEncoding encoding);
void WriteRgb(const std::string& path, const RgbImage& image);
void WriteLabels(const std::string& path, const LabelImage& image);

}  // namespace dataset
}  // namespace terrain
