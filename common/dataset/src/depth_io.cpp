#include <cctype>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "terrain/dataset/frame.h"
#include "terrain/dataset/image_io.h"

namespace terrain {
namespace dataset {
namespace {

std::string Lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

DatasetOptions::DepthEncoding Resolve(const std::string& path, DatasetOptions::DepthEncoding e) {
  if (e != DatasetOptions::AUTO) return e;
  const std::string ext = Lower(std::filesystem::path(path).extension().string());
  if (ext == ".png") return DatasetOptions::PNG16;
  if (ext == ".pgm") return DatasetOptions::PGM16_BE;
  throw DatasetError(path + ": cannot tell the depth encoding from the extension '" + ext +
                     "' (expected .png or .pgm, or set depth_encoding)");
}

const char* DepthName(int depth) {
  switch (depth) {
    case CV_8U: return "8-bit";
    case CV_8S: return "8-bit signed";
    case CV_16U: return "16-bit";
    case CV_16S: return "16-bit signed";
    case CV_32F: return "32-bit float";
    default: return "non-8/16-bit";
  }
}

cv::Mat ImreadChecked(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw DatasetError(path + ": missing image file");
  cv::Mat m;
  try {
    m = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw DatasetError(path + ": unreadable image: " + e.what());
  }
  if (m.empty()) throw DatasetError(path + ": unreadable image (corrupt or unsupported format)");
  return m;
}

// Binary PGM (P5) with maxval > 255: two bytes per sample, most significant first.
DepthImage ReadPgm16(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DatasetError(path + ": missing or unreadable depth file");
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  size_t pos = 0;
  auto skip_space = [&]() {
    while (pos < bytes.size()) {
      if (bytes[pos] == '#') {
        while (pos < bytes.size() && bytes[pos] != '\n') ++pos;
      } else if (std::isspace(static_cast<unsigned char>(bytes[pos]))) {
        ++pos;
      } else {
        break;
      }
    }
  };
  auto read_int = [&](const char* what) {
    skip_space();
    long value = 0;
    size_t start = pos;
    while (pos < bytes.size() && std::isdigit(static_cast<unsigned char>(bytes[pos]))) {
      value = value * 10 + (bytes[pos] - '0');
      if (value > 1'000'000) break;
      ++pos;
    }
    if (pos == start) throw DatasetError(path + ": malformed PGM header (no " + what + ")");
    return value;
  };
  if (bytes.size() < 2 || bytes[0] != 'P' || bytes[1] != '5') {
    throw DatasetError(path + ": not a binary PGM (P5) file");
  }
  pos = 2;
  const long width = read_int("width");
  const long height = read_int("height");
  const long maxval = read_int("maxval");
  if (width <= 0 || height <= 0 || width > 16384 || height > 16384) {
    throw DatasetError(path + ": bad PGM size " + std::to_string(width) + "x" + std::to_string(height));
  }
  if (maxval <= 255) {
    throw DatasetError(path + ": wrong bit depth: 8-bit PGM (maxval " + std::to_string(maxval) +
                       "), expected 16-bit depth");
  }
  if (maxval > 65535) throw DatasetError(path + ": bad PGM maxval " + std::to_string(maxval));
  ++pos;  // the single whitespace byte after maxval
  const size_t n = static_cast<size_t>(width) * height;
  if (bytes.size() < pos + 2 * n) {
    throw DatasetError(path + ": truncated PGM: " + std::to_string(bytes.size() - pos) +
                       " data bytes, expected " + std::to_string(2 * n));
  }
  DepthImage img;
  img.width = static_cast<int>(width);
  img.height = static_cast<int>(height);
  img.data.resize(n);
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data() + pos);
  for (size_t i = 0; i < n; ++i) img.data[i] = static_cast<uint16_t>((p[2 * i] << 8) | p[2 * i + 1]);
  return img;
}

void WriteOrThrow(const std::string& path, const cv::Mat& m) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, m);
  } catch (const cv::Exception& e) {
    throw DatasetError(path + ": cannot write image: " + e.what());
  }
  if (!ok) throw DatasetError(path + ": cannot write image");
}

}  // namespace

DepthImage ReadDepth(const std::string& path, DatasetOptions::DepthEncoding encoding) {
  const auto e = Resolve(path, encoding);
  if (e == DatasetOptions::PGM16_BE) return ReadPgm16(path);
  const cv::Mat m = ImreadChecked(path);
  if (m.channels() != 1) {
    throw DatasetError(path + ": depth image has " + std::to_string(m.channels()) +
                       " channels, expected 1");
  }
  if (m.depth() != CV_16U) {
    throw DatasetError(path + ": wrong bit depth: " + DepthName(m.depth()) +
                       " depth image, expected 16-bit unsigned");
  }
  DepthImage img;
  img.width = m.cols;
  img.height = m.rows;
  img.data.resize(static_cast<size_t>(m.cols) * m.rows);
  for (int r = 0; r < m.rows; ++r) {
    const uint16_t* row = m.ptr<uint16_t>(r);
    std::copy(row, row + m.cols, img.data.begin() + static_cast<size_t>(r) * m.cols);
  }
  return img;
}

RgbImage ReadRgb(const std::string& path) {
  const cv::Mat m = ImreadChecked(path);
  if (m.depth() != CV_8U) {
    throw DatasetError(path + ": wrong bit depth: " + DepthName(m.depth()) +
                       " colour image, expected 8-bit");
  }
  cv::Mat rgb;
  switch (m.channels()) {
    case 1: cv::cvtColor(m, rgb, cv::COLOR_GRAY2RGB); break;
    case 3: cv::cvtColor(m, rgb, cv::COLOR_BGR2RGB); break;
    case 4: cv::cvtColor(m, rgb, cv::COLOR_BGRA2RGB); break;
    default:
      throw DatasetError(path + ": colour image has " + std::to_string(m.channels()) + " channels");
  }
  RgbImage img;
  img.width = rgb.cols;
  img.height = rgb.rows;
  img.data.resize(static_cast<size_t>(rgb.cols) * rgb.rows * 3);
  for (int r = 0; r < rgb.rows; ++r) {
    const uint8_t* row = rgb.ptr<uint8_t>(r);
    std::copy(row, row + 3 * rgb.cols, img.data.begin() + static_cast<size_t>(r) * rgb.cols * 3);
  }
  return img;
}

LabelImage ReadLabels(const std::string& path) {
  const cv::Mat m = ImreadChecked(path);
  if (m.channels() != 1 || m.depth() != CV_8U) {
    throw DatasetError(path + ": label image must be 8-bit single-channel (class ids), got " +
                       std::to_string(m.channels()) + " channel(s) of " + DepthName(m.depth()));
  }
  LabelImage img;
  img.width = m.cols;
  img.height = m.rows;
  img.data.resize(static_cast<size_t>(m.cols) * m.rows);
  for (int r = 0; r < m.rows; ++r) {
    const uint8_t* row = m.ptr<uint8_t>(r);
    std::copy(row, row + m.cols, img.data.begin() + static_cast<size_t>(r) * m.cols);
  }
  return img;
}

void WriteDepth(const std::string& path, const DepthImage& image,
                DatasetOptions::DepthEncoding encoding) {
  if (image.data.size() != static_cast<size_t>(image.width) * image.height) {
    throw DatasetError(path + ": depth buffer size does not match " + std::to_string(image.width) +
                       "x" + std::to_string(image.height));
  }
  if (Resolve(path, encoding) == DatasetOptions::PGM16_BE) {
    std::ofstream out(path, std::ios::binary);
    out << "P5\n" << image.width << " " << image.height << "\n65535\n";
    std::string data(image.data.size() * 2, '\0');
    for (size_t i = 0; i < image.data.size(); ++i) {
      data[2 * i] = static_cast<char>(image.data[i] >> 8);
      data[2 * i + 1] = static_cast<char>(image.data[i] & 0xff);
    }
    out.write(data.data(), static_cast<std::streamsize>(data.size()));
    if (!out) throw DatasetError(path + ": cannot write depth file");
    return;
  }
  const cv::Mat m(image.height, image.width, CV_16UC1, const_cast<uint16_t*>(image.data.data()));
  WriteOrThrow(path, m);
}

void WriteRgb(const std::string& path, const RgbImage& image) {
  if (image.data.size() != static_cast<size_t>(image.width) * image.height * 3) {
    throw DatasetError(path + ": colour buffer size does not match " + std::to_string(image.width) +
                       "x" + std::to_string(image.height) + "x3");
  }
  const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<uint8_t*>(image.data.data()));
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  WriteOrThrow(path, bgr);
}

void WriteLabels(const std::string& path, const LabelImage& image) {
  if (image.data.size() != static_cast<size_t>(image.width) * image.height) {
    throw DatasetError(path + ": label buffer size does not match " + std::to_string(image.width) +
                       "x" + std::to_string(image.height));
  }
  const cv::Mat m(image.height, image.width, CV_8UC1, const_cast<uint8_t*>(image.data.data()));
  WriteOrThrow(path, m);
}

}  // namespace dataset
}  // namespace terrain
