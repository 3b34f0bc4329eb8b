// `terrain train`, `terrain eval` and `terrain classify` end to end on simulator maps: the
// service-path protocol by default (every block classified, labelled blocks scored; the
// labelled-only protocol under its flag and named in the output), the calibration of the
// probabilities in the JSON, and bad input - a map without ground truth, a model of another
// class catalogue, NaN features - refused with a clear message and nothing written.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "terrain/octree/map_files.h"
#include "terrain/testing/process.h"

namespace terrain {
namespace {

namespace fs = std::filesystem;

std::string Terrain() { return testing::BinDir() + "/terrain"; }

int RunTool(const std::vector<std::string>& argv, std::string* out = nullptr, std::string* err = nullptr) {
  std::string o, e;
  const int code = testing::RunCommand(argv, &o, &e, std::chrono::seconds(600));
  if (out) *out = o;
  if (err) *err = e;
  return code;
}

std::string Contents(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

class ClassifierCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = ::testing::TempDir() + "/classifier_cli_test";
    fs::remove_all(root_);
    fs::create_directories(root_);
    // Two small labelled campus maps (6 x 6 m, 12 frames): one to train on, one to evaluate.
    for (const char* seed : {"3", "4"}) {
      const std::string ds = root_ + "/ds" + seed, map = root_ + "/map" + seed;
      ASSERT_EQ(RunTool({Terrain(), "sim", "--scene", "campus", "--seed", seed, "--frames", "12", "--size-x", "6",
                     "--size-y", "6", "--out", ds, "--log-level", "warn"}), 0);
      ASSERT_EQ(RunTool({Terrain(), "map", "--dataset", ds, "--out", map, "--log-level", "warn"}), 0);
    }
    ASSERT_EQ(RunTool({Terrain(), "train", "--maps", root_ + "/map3", "--out", root_ + "/model", "--trees", "20",
                   "--seed", "5", "--log-level", "warn"}), 0);
  }
  static std::string root_;
};
std::string ClassifierCliTest::root_;

TEST_F(ClassifierCliTest, EvalMeasuresTheServicePathAndNamesTheProtocol) {
  std::string out, err;
  ASSERT_EQ(RunTool({Terrain(), "eval", "--model", root_ + "/model", "--maps", root_ + "/map4", "--json", "--no-png"},
                &out, &err), 0) << err;
  const auto service = nlohmann::json::parse(out);
  EXPECT_EQ(service["protocol"], "service path");
  for (const char* m : {"svm", "rt", "rt_crf"}) {
    ASSERT_TRUE(service.contains(m)) << m;
    EXPECT_GT(service[m]["evaluated"].get<int64_t>(), 100) << m;
    const double ece = service[m]["calibration"]["ece"].get<double>();
    std::cout << "[ figures ] " << m << ": accuracy " << service[m]["accuracy"].get<double>() << ", ECE " << ece << "\n";
    EXPECT_GE(ece, 0.0);
    EXPECT_LT(ece, 0.5);
  }
  // The product's claims on this small model (measured: RT 83.2 %, RT+CRF 86.1 %, ECE of
  // RT+CRF 0.063): the CRF above RT on the service path, its probabilities calibrated within
  // twice that.
  EXPECT_GT(service["rt_crf"]["accuracy"].get<double>(), service["rt"]["accuracy"].get<double>());
  EXPECT_LT(service["rt_crf"]["calibration"]["ece"].get<double>(), 0.12);
  // The labelled-only protocol scores the same blocks, and per-block methods agree.
  ASSERT_EQ(RunTool({Terrain(), "eval", "--model", root_ + "/model", "--maps", root_ + "/map4", "--json", "--no-png",
                 "--labelled-only"}, &out, &err), 0) << err;
  const auto labelled = nlohmann::json::parse(out);
  EXPECT_EQ(labelled["protocol"], "labelled-only");
  EXPECT_EQ(labelled["rt"]["evaluated"], service["rt"]["evaluated"]);
  EXPECT_EQ(labelled["rt"]["accuracy"], service["rt"]["accuracy"]);
  // The map has blocks without ground truth (the plain around the scene), so the model has a
  // no-class detector.
  EXPECT_TRUE(fs::exists(root_ + "/model/no_class.yml.gz"));
  ASSERT_EQ(RunTool({Terrain(), "eval", "--model", root_ + "/model", "--maps", root_ + "/map4", "--no-png"}, &out, &err), 0);
  EXPECT_NE(out.find("protocol: service path"), std::string::npos) << out;
  EXPECT_NE(out.find("expected calibration error"), std::string::npos) << out;
}

TEST_F(ClassifierCliTest, AMapWithoutGroundTruthIsRefused) {
  // The same frames without label images: a map with no labelled block.
  const std::string ds = root_ + "/ds_unlabelled", map = root_ + "/map_unlabelled";
  fs::remove_all(ds);
  fs::copy(root_ + "/ds4", ds, fs::copy_options::recursive);
  fs::remove_all(ds + "/labels");
  ASSERT_EQ(RunTool({Terrain(), "map", "--dataset", ds, "--out", map, "--log-level", "warn"}), 0);
  std::string out, err;
  EXPECT_EQ(RunTool({Terrain(), "eval", "--model", root_ + "/model", "--maps", root_ + "/map4", map, "--no-png"}, &out, &err), 1);
  EXPECT_NE(err.find(map + " has no block with ground truth"), std::string::npos) << err;
  EXPECT_EQ(RunTool({Terrain(), "train", "--maps", map, "--out", root_ + "/model_unlabelled", "--trees", "5"}, &out, &err), 1);
  EXPECT_NE(err.find("no labelled block"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(root_ + "/model_unlabelled/model.json"));
}

TEST_F(ClassifierCliTest, AModelOfAnotherCatalogueIsRefusedAndNothingIsWritten) {
  const std::string ds = root_ + "/ds_lab", map = root_ + "/map_lab";
  ASSERT_EQ(RunTool({Terrain(), "sim", "--scene", "lab", "--seed", "2", "--frames", "4", "--out", ds, "--log-level", "warn"}), 0);
  ASSERT_EQ(RunTool({Terrain(), "map", "--dataset", ds, "--out", map, "--log-level", "warn"}), 0);
  const std::string octree_before = Contents(map + "/octree.ot");
  std::string out, err;
  EXPECT_EQ(RunTool({Terrain(), "classify", "--map", map, "--model", root_ + "/model"}, &out, &err), 1);
  EXPECT_NE(err.find("are not the 'outdoor' catalogue"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(map + "/labels.json"));
  EXPECT_EQ(Contents(map + "/octree.ot"), octree_before);
  EXPECT_EQ(RunTool({Terrain(), "eval", "--model", root_ + "/model", "--maps", map, "--no-png"}, &out, &err), 1);
  EXPECT_NE(err.find("are not the 'outdoor' catalogue"), std::string::npos) << err;
}

TEST_F(ClassifierCliTest, NaNFeaturesAreRefusedNamingTheBlockAndNothingIsWritten) {
  const std::string map = root_ + "/map_nan";
  fs::remove_all(map);
  fs::copy(root_ + "/map4", map, fs::copy_options::recursive);
  octree::BlockFile file = octree::ReadMapBlocks(map);
  ASSERT_GT(file.blocks.size(), 10u);
  file.blocks[7].median_height = std::numeric_limits<float>::quiet_NaN();
  octree::WriteBlockFile(map + "/blocks.pb", file);
  const std::string octree_before = Contents(map + "/octree.ot");
  std::string out, err;
  EXPECT_EQ(RunTool({Terrain(), "classify", "--map", map, "--model", root_ + "/model"}, &out, &err), 1);
  const std::string key = "(" + std::to_string(file.blocks[7].key.x) + ", " + std::to_string(file.blocks[7].key.y) +
                          ", " + std::to_string(file.blocks[7].key.z) + ")";
  EXPECT_NE(err.find(key), std::string::npos) << err;
  EXPECT_NE(err.find("not finite"), std::string::npos) << err;
  EXPECT_FALSE(fs::exists(map + "/labels.json"));
  EXPECT_EQ(Contents(map + "/octree.ot"), octree_before);
  EXPECT_EQ(RunTool({Terrain(), "eval", "--model", root_ + "/model", "--maps", map, "--no-png"}, &out, &err), 1);
  EXPECT_NE(err.find("not finite"), std::string::npos) << err;
  // The good map classifies and writes both.
  ASSERT_EQ(RunTool({Terrain(), "classify", "--map", root_ + "/map4", "--model", root_ + "/model"}, &out, &err), 0) << err;
  EXPECT_TRUE(fs::exists(root_ + "/map4/labels.json"));
}

}  // namespace
}  // namespace terrain
