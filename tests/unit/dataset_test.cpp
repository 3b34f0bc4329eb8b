// Dataset reader/writer: real TUM (factor 5000) and NYU (PGM mm + pose.txt) frames, another
// depth factor, association, round trip, and bad input that names the file.
#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "terrain/dataset/image_io.h"
#include "terrain/dataset/reader.h"
#include "terrain/dataset/writer.h"

namespace fs = std::filesystem;
using terrain::map_types::CameraModel;
using terrain::dataset::DatasetError;
using terrain::dataset::DatasetOptions;
using terrain::dataset::DatasetReader;
using terrain::dataset::DatasetWriter;
using terrain::dataset::Frame;

namespace {

fs::path DataDir() {
  const char* src = std::getenv("TERRAIN_SOURCE_DIR");
  return fs::path(src ? src : ".") / "tests" / "data";
}

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("terrain_dataset_test_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

double MedianValidDepth(const Frame& f) {
  std::vector<double> d;
  for (uint16_t v : f.depth) {
    if (v > 0) d.push_back(v / f.depth_scale);
  }
  if (d.empty()) return 0.0;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

CameraModel SmallCamera(double depth_scale) {
  CameraModel k;
  k.fx = k.fy = 20.0;
  k.cx = 7.5;
  k.cy = 5.5;
  k.width = 16;
  k.height = 12;
  k.depth_scale = depth_scale;
  k.min_depth = 0.2;
  k.max_depth = 6.0;
  return k;
}

Frame SmallFrame(int64_t stamp_ns, double depth_scale, int seed) {
  Frame f;
  f.stamp_ns = stamp_ns;
  f.width = 16;
  f.height = 12;
  f.depth_scale = depth_scale;
  f.depth.resize(f.PixelCount());
  f.rgb.resize(f.PixelCount() * 3);
  f.labels.resize(f.PixelCount());
  for (size_t i = 0; i < f.PixelCount(); ++i) {
    f.depth[i] = static_cast<uint16_t>((1.0 + 0.01 * ((i + seed) % 100)) * depth_scale);
    f.rgb[3 * i] = static_cast<uint8_t>(i + seed);
    f.rgb[3 * i + 1] = static_cast<uint8_t>(2 * i);
    f.rgb[3 * i + 2] = static_cast<uint8_t>(255 - i);
    f.labels[i] = static_cast<uint8_t>((i + seed) % 8);
  }
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(0.1 * seed, -0.2, 1.0);
  pose.linear() = Eigen::AngleAxisd(0.3 * seed, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  f.camera_to_world = pose;
  return f;
}

void WriteText(const fs::path& p, const std::string& text) {
  std::ofstream out(p);
  out << text;
}

template <typename Fn>
std::string ErrorOf(Fn fn) {
  try {
    fn();
  } catch (const DatasetError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Stamp, ParsesExactlyAndFormats) {
  EXPECT_EQ(terrain::dataset::ParseStampNs("1305031102.175304"), 1305031102175304000LL);
  EXPECT_EQ(terrain::dataset::ParseStampNs("3"), 3000000000LL);
  EXPECT_EQ(terrain::dataset::FormatStamp(1305031102175304000LL), "1305031102.175304000");
  EXPECT_THROW(terrain::dataset::ParseStampNs("12a"), std::invalid_argument);
  EXPECT_THROW(terrain::dataset::ParseStampNs("-1.0"), std::invalid_argument);
}

TEST(RealData, TumFr2PngFactor5000) {
  DatasetOptions o;
  o.mutable_camera()->set_fx(520.9);
  o.mutable_camera()->set_fy(521.0);
  o.mutable_camera()->set_cx(325.1);
  o.mutable_camera()->set_cy(249.7);
  DatasetReader reader((DataDir() / "tum_fr2_2frames").string(), o);
  ASSERT_EQ(reader.size(), 2u);
  const Frame f = reader.Read(0);
  EXPECT_EQ(f.width, 640);
  EXPECT_EQ(f.height, 480);
  EXPECT_DOUBLE_EQ(f.depth_scale, 5000.0);
  EXPECT_EQ(f.rgb.size(), 640u * 480u * 3u);
  EXPECT_FALSE(f.camera_to_world.has_value());
  const double median = MedianValidDepth(f);
  EXPECT_GT(median, 0.5);  // a desk seen from a hand-held Kinect
  EXPECT_LT(median, 4.0);
  EXPECT_EQ(reader.Read(1).stamp_ns, 2000000000LL);
}

TEST(RealData, Open3dTumFrame) {
  DatasetReader reader((DataDir() / "open3d_tum_frame").string(), DatasetOptions());
  ASSERT_EQ(reader.size(), 1u);
  const Frame f = reader.Read(0);
  const double median = MedianValidDepth(f);
  EXPECT_GT(median, 0.5);
  EXPECT_LT(median, 4.0);
}

TEST(RealData, OtherDepthFactorScalesDepth) {
  // The same PNGs read with factor 10000 give half the depth: the factor is an option.
  DatasetOptions o5000, o10000;
  o10000.mutable_camera()->set_depth_scale(10000.0);
  const std::string dir = (DataDir() / "open3d_tum_frame").string();
  const double d5000 = MedianValidDepth(DatasetReader(dir, o5000).Read(0));
  const double d10000 = MedianValidDepth(DatasetReader(dir, o10000).Read(0));
  EXPECT_NEAR(d10000, d5000 / 2.0, 1e-9);
}

TEST(RealData, NyuPgmMillimetresWithPoses) {
  DatasetOptions o;
  o.set_layout(DatasetOptions::NYU);
  o.mutable_camera()->set_fx(518.0);
  o.mutable_camera()->set_fy(519.0);
  o.mutable_camera()->set_cx(325.5);
  o.mutable_camera()->set_cy(253.5);
  DatasetReader reader((DataDir() / "nyu_dining_5frames").string(), o);
  ASSERT_EQ(reader.size(), 5u);
  EXPECT_DOUBLE_EQ(reader.camera().depth_scale, 1000.0);  // NYU default: millimetres
  const Frame f = reader.Read(0);
  EXPECT_EQ(f.width, 640);
  EXPECT_DOUBLE_EQ(f.depth_scale, 1000.0);
  // Big-endian decoding: a dining room is a few metres deep (byte-swapped values would be
  // tens of metres).
  const double median = MedianValidDepth(f);
  EXPECT_GT(median, 0.8);
  EXPECT_LT(median, 6.0);
  size_t invalid = std::count(f.depth.begin(), f.depth.end(), 0);
  EXPECT_GT(invalid, f.PixelCount() / 10);  // ~32 % invalid incl. the white border
  ASSERT_TRUE(f.camera_to_world.has_value());
  // pose.txt line 1: -0.228993 0.00645704 0.0287837 -0.0004327 -0.113131 -0.0326832 0.993042
  EXPECT_NEAR(f.camera_to_world->translation().x(), -0.228993, 1e-9);
  const Eigen::Quaterniond q(f.camera_to_world->linear());
  EXPECT_NEAR(std::abs(q.w()), 0.993042 / Eigen::Vector4d(-0.0004327, -0.113131, -0.0326832, 0.993042).norm(), 1e-6);
  const Frame last = reader.Read(4);
  EXPECT_NEAR(last.camera_to_world->translation().z(), 1.6215, 1e-9);
  EXPECT_GT(last.stamp_ns, f.stamp_ns);
}

TEST(RoundTrip, WriterAndReaderAgreeAtFactor1000) {
  const fs::path dir = TempDir("roundtrip");
  {
    DatasetWriter w(dir.string(), SmallCamera(1000.0));
    for (int i = 0; i < 3; ++i) w.Write(SmallFrame(1'000'000'000LL + i * 100'000'000LL, 1000.0, i));
  }
  DatasetReader reader(dir.string(), DatasetOptions());
  EXPECT_DOUBLE_EQ(reader.camera().depth_scale, 1000.0);  // from camera.json
  EXPECT_DOUBLE_EQ(reader.camera().fx, 20.0);
  ASSERT_EQ(reader.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    const Frame expected = SmallFrame(1'000'000'000LL + i * 100'000'000LL, 1000.0, i);
    const Frame f = reader.Read(i);
    EXPECT_EQ(f.stamp_ns, expected.stamp_ns);
    EXPECT_EQ(f.depth, expected.depth);
    EXPECT_EQ(f.rgb, expected.rgb);
    EXPECT_EQ(f.labels, expected.labels);
    ASSERT_TRUE(f.camera_to_world.has_value());
    EXPECT_TRUE(f.camera_to_world->isApprox(*expected.camera_to_world, 1e-6));
    EXPECT_NEAR(f.DepthAt(3, 2), expected.DepthAt(3, 2), 1e-12);
  }
}

TEST(Association, NearestTimestampAndPoseInterpolation) {
  const fs::path dir = TempDir("assoc");
  fs::create_directories(dir / "rgb");
  fs::create_directories(dir / "depth");
  const Frame f = SmallFrame(0, 5000.0, 1);
  for (int i = 0; i < 3; ++i) {
    terrain::dataset::WriteDepth((dir / "depth" / (std::to_string(i) + ".png")).string(),
                                 {16, 12, f.depth}, DatasetOptions::PNG16);
    terrain::dataset::WriteRgb((dir / "rgb" / (std::to_string(i) + ".png")).string(), {16, 12, f.rgb});
  }
  WriteText(dir / "rgb.txt", "# rgb\n10.000 rgb/0.png\n10.105 rgb/1.png\n10.300 rgb/2.png\n");
  WriteText(dir / "depth.txt", "10.010 depth/0.png\n10.100 depth/1.png\n10.250 depth/2.png\n");
  WriteText(dir / "groundtruth.txt",
            "10.0 0 0 0 0 0 0 1\n10.2 2 0 0 0 0 0 1\n");
  DatasetOptions o;
  o.mutable_camera()->set_width(16);
  o.mutable_camera()->set_height(12);
  o.set_max_pose_gap_s(0.5);
  DatasetReader reader(dir.string(), o);
  ASSERT_EQ(reader.size(), 2u);  // 10.250 has no rgb within 20 ms
  EXPECT_EQ(reader.unassociated(), 1u);
  EXPECT_EQ(reader.entries()[0].rgb_path, (dir / "rgb/0.png").string());
  EXPECT_EQ(reader.entries()[1].rgb_path, (dir / "rgb/1.png").string());
  ASSERT_TRUE(reader.entries()[1].camera_to_world.has_value());
  EXPECT_NEAR(reader.entries()[1].camera_to_world->translation().x(), 1.0, 1e-9);  // halfway
}

TEST(BadInput, ErrorsNameTheFileAndLine) {
  const fs::path dir = TempDir("bad");
  {
    DatasetWriter w(dir.string(), SmallCamera(5000.0));
    for (int i = 0; i < 4; ++i) w.Write(SmallFrame(1'000'000'000LL * (i + 1), 5000.0, i));
  }
  const std::string rgb_txt = (dir / "rgb.txt").string();
  const std::string original_rgb = [&] {
    std::ifstream in(rgb_txt);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }();
  // Unsorted timestamps.
  WriteText(rgb_txt, "2.0 rgb/a.png\n1.0 rgb/b.png\n");
  std::string e = ErrorOf([&] { DatasetReader(dir.string(), DatasetOptions()); });
  EXPECT_NE(e.find("rgb.txt:2"), std::string::npos) << e;
  EXPECT_NE(e.find("unsorted"), std::string::npos) << e;
  // Duplicate timestamps.
  WriteText(rgb_txt, "1.0 rgb/a.png\n1.0 rgb/b.png\n");
  e = ErrorOf([&] { DatasetReader(dir.string(), DatasetOptions()); });
  EXPECT_NE(e.find("rgb.txt:2"), std::string::npos) << e;
  EXPECT_NE(e.find("duplicate"), std::string::npos) << e;
  // Malformed line.
  WriteText(rgb_txt, "# c\n1.0\n");
  e = ErrorOf([&] { DatasetReader(dir.string(), DatasetOptions()); });
  EXPECT_NE(e.find("rgb.txt:2"), std::string::npos) << e;
  WriteText(rgb_txt, "1.0x rgb/a.png\n");
  e = ErrorOf([&] { DatasetReader(dir.string(), DatasetOptions()); });
  EXPECT_NE(e.find("rgb.txt:1"), std::string::npos) << e;
  WriteText(rgb_txt, original_rgb);

  // Frame-level errors: missing image, wrong bit depth, size mismatch. Next() skips them.
  DatasetReader ok(dir.string(), DatasetOptions());
  ASSERT_EQ(ok.size(), 4u);
  fs::remove(ok.entries()[0].rgb_path);
  cv::imwrite(ok.entries()[1].depth_path, cv::Mat(12, 16, CV_8UC1, cv::Scalar(7)));
  cv::imwrite(ok.entries()[2].rgb_path, cv::Mat(10, 16, CV_8UC3, cv::Scalar(1, 2, 3)));
  e = ErrorOf([&] { ok.Read(0); });
  EXPECT_NE(e.find(ok.entries()[0].rgb_path), std::string::npos) << e;
  EXPECT_NE(e.find("missing"), std::string::npos) << e;
  e = ErrorOf([&] { ok.Read(1); });
  EXPECT_NE(e.find(ok.entries()[1].depth_path), std::string::npos) << e;
  EXPECT_NE(e.find("bit depth"), std::string::npos) << e;
  e = ErrorOf([&] { ok.Read(2); });
  EXPECT_NE(e.find(ok.entries()[2].rgb_path), std::string::npos) << e;
  std::vector<int64_t> read;
  while (auto f = ok.Next()) read.push_back(f->stamp_ns);
  ASSERT_EQ(read.size(), 1u);
  EXPECT_EQ(read[0], 4'000'000'000LL);
  EXPECT_EQ(ok.skipped(), 3u);
  EXPECT_EQ(ok.errors().size(), 3u);

  // Malformed ground truth and camera.json.
  WriteText(dir / "groundtruth.txt", "1.0 0 0 0 0 0 0\n");
  e = ErrorOf([&] { DatasetReader(dir.string(), DatasetOptions()); });
  EXPECT_NE(e.find("groundtruth.txt:1"), std::string::npos) << e;
  fs::remove(dir / "groundtruth.txt");
  WriteText(dir / "camera.json", R"({"fx": 1, "fy": 1, "cx": 0, "cy": 0, "width": 16})");
  e = ErrorOf([&] { DatasetReader(dir.string(), DatasetOptions()); });
  EXPECT_NE(e.find("camera.json"), std::string::npos) << e;
  EXPECT_NE(e.find("height"), std::string::npos) << e;
}

TEST(BadInput, PgmErrors) {
  const fs::path dir = TempDir("pgm");
  const std::string p8 = (dir / "8bit.pgm").string();
  WriteText(p8, std::string("P5\n2 2\n255\n") + std::string(4, '\x01'));
  std::string e = ErrorOf([&] { terrain::dataset::ReadDepth(p8, DatasetOptions::AUTO); });
  EXPECT_NE(e.find(p8), std::string::npos) << e;
  EXPECT_NE(e.find("bit depth"), std::string::npos) << e;
  const std::string trunc = (dir / "trunc.pgm").string();
  WriteText(trunc, std::string("P5\n2 2\n65535\n") + std::string(5, '\x01'));
  e = ErrorOf([&] { terrain::dataset::ReadDepth(trunc, DatasetOptions::AUTO); });
  EXPECT_NE(e.find("truncated"), std::string::npos) << e;
  // Round trip of a big-endian PGM.
  const std::string rt = (dir / "rt.pgm").string();
  terrain::dataset::WriteDepth(rt, {2, 1, {0x1234, 7}}, DatasetOptions::AUTO);
  const auto img = terrain::dataset::ReadDepth(rt, DatasetOptions::PGM16_BE);
  EXPECT_EQ(img.data, (std::vector<uint16_t>{0x1234, 7}));
}
