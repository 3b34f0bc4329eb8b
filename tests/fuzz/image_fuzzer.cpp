// Fuzz target: depth, colour and label image decoding as the dataset loader does it
// (common/dataset/src/depth_io.cpp: ReadDepth / ReadRgb / ReadLabels over OpenCV's imread and
// our own 16-bit PGM reader).
// Input: the bytes of one image file. It is written as depth.png, depth.pgm and image.png and
// read with every reader that applies; whatever a reader returns must be consistent
// (width x height values, positive sizes), everything else must be a DatasetError.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_support.h"
#include "terrain/dataset/frame.h"
#include "terrain/dataset/image_io.h"

namespace ds = terrain::dataset;

namespace {

template <typename Image>
void Check(const Image& image, size_t channels) {
  if (image.width <= 0 || image.height <= 0) __builtin_trap();
  if (image.data.size() != static_cast<size_t>(image.width) * image.height * channels) __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  terrain::fuzz::QuietLogging();
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace fz = terrain::fuzz;
  const std::string png = fz::WriteScratchFile("image.png", data, size);
  const std::string pgm = fz::WriteScratchFile("depth.pgm", data, size);
  try {
    Check(ds::ReadDepth(pgm, ds::DatasetOptions::AUTO), 1);
  } catch (const ds::DatasetError&) {
  }
  try {
    Check(ds::ReadDepth(png, ds::DatasetOptions::AUTO), 1);
  } catch (const ds::DatasetError&) {
  }
  try {
    Check(ds::ReadRgb(png), 3);
  } catch (const ds::DatasetError&) {
  }
  try {
    Check(ds::ReadLabels(png), 1);
  } catch (const ds::DatasetError&) {
  }
  return 0;
}
