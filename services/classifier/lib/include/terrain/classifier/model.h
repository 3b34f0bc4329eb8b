#pragma once
// Trained models on disk, training sets from labelled maps, and the train / classify /
// evaluate pipeline the command line and the service share.
//
// A model directory holds
//   rt.yml.gz        the Random Trees forest, cv::ml format (cv::ml::RTrees::save)
//   svm.yml.gz       the one-vs-rest RBF SVMs and the feature standardisation (cv::FileStorage)
//   no_class.yml.gz  the no-class detector (a binary forest; absent when the training maps had
//                    no block of no known class)
//   model.json   our metadata: format version, model id, class catalogue name and class names,
//                feature layout (name, length, version), training statistics, CRF theta,
//                beta and feature scales, and the training options (protobuf text).
// Loading checks every file; a model is refused (ModelError naming both sides) when its
// feature layout or class list differs from what the caller expects.
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "services/classifier/lib/classifier_options.pb.h"
#include "terrain/classes/catalogue.h"
#include "terrain/classifier/classifier.h"
#include "terrain/classifier/crf.h"
#include "terrain/classifier/evaluation.h"
#include "terrain/classifier/features.h"

namespace terrain {
namespace classifier {

// 2: CRF with observation-weighted unaries, edge types, class pairs and the no-class detector.
constexpr int kModelFormatVersion = 2;

struct ModelMetadata {
  int format_version = kModelFormatVersion;
  std::string model_id;                  // identifies the trained model (BlockLabelBatch)
  std::string catalogue;                 // "outdoor" | "indoor"
  std::vector<std::string> class_names;  // in id order
  FeatureLayout layout;
  std::vector<TrainingStats> training;   // one per trained classifier
  LearningStats crf_learning;
  std::string options_text;              // ClassifierOptions used for training (proto text)
};

struct TerrainModel {
  ModelMetadata metadata;
  std::unique_ptr<RandomTreesClassifier> rt;
  std::unique_ptr<SvmClassifier> svm;
  // P(no known class) of a block: class 1 of this two-class forest (0 = one of the catalogue's
  // classes). Null when the training maps had no such block.
  std::unique_ptr<RandomTreesClassifier> no_class;
  CrfParameters crf;
  ClassifierOptions options;  // the training options (inference options may be overridden)

  int class_count() const { return static_cast<int>(metadata.class_names.size()); }
  // The classifier of a method name ("rt", "svm"); throws ModelError if the model lacks it.
  const Classifier& ClassifierFor(const std::string& method) const;
};

// Writes the model directory (created if needed). Throws ModelError naming the file on failure.
void SaveModel(const TerrainModel& model, const std::string& directory);
// Reads a model directory. Throws ModelError naming the file for missing or corrupt files.
TerrainModel LoadModel(const std::string& directory);
// As LoadModel, and refuses a model whose feature layout or class list (catalogue name and
// class names) differs from the expected ones: the error names both.
TerrainModel LoadModel(const std::string& directory, const FeatureLayout& expected_layout,
                       const classes::Catalogue& expected_catalogue);
// The compatibility check of LoadModel alone; throws ModelError.
void CheckCompatible(const ModelMetadata& metadata, const FeatureLayout& expected_layout,
                     const classes::Catalogue& expected_catalogue, const std::string& source);

// Training / evaluation sets from labelled maps (one BlockSample vector per map).
struct LabelledSet {
  cv::Mat features;                          // N x layout.length CV_32F
  cv::Mat labels;                            // N x 1 CV_32S, class ids
  std::vector<std::pair<int, int>> origin;   // (map index, sample index) of each row
  std::vector<int> class_counts;             // rows per class id
};

// The CRF's unary input for blocks with the given feature matrix: RT probabilities and the
// no-class detector's P(no known class) (empty without a detector).
BlockUnaries ComputeUnaries(const TerrainModel& model, const cv::Mat& features);

// Rows for every sample with a known label and at least min_point_count points. Throws
// std::invalid_argument naming map and block for a label outside the class list (not 255)
// or a non-finite feature.
LabelledSet BuildLabelledSet(const std::vector<std::vector<BlockSample>>& maps,
                             const FeatureLayout& layout, int class_count, int min_point_count);

// Cross-fitting fold (0..folds-1) of every row of `set`: the blocks of each map are grouped in
// square tiles of tile_blocks x tile_blocks blocks (x, y; all z), dealt to the folds by a hash
// of (seed, map, tile), so that every fold keeps every map (and class) in its training part
// and neighbouring blocks share their fold (see CrfOptions::unary_folds). Throws
// std::invalid_argument for folds < 1 or tile_blocks < 1.
std::vector<int> CrossFittingFolds(const std::vector<std::vector<BlockSample>>& maps,
                                   const LabelledSet& set, int folds, int tile_blocks,
                                   uint64_t seed);
// The fold of one block of map `map_index` (the rule of CrossFittingFolds, for any block).
int CrossFittingFold(int map_index, const BlockKey& key, int folds, int tile_blocks, uint64_t seed);

// Trains RT and SVM on the labelled blocks of all maps, the no-class detector (NoClassOptions),
// then the CRF theta on the maps' whole graphs with cross-fitted unaries (see
// CrfOptions::unary_folds), logging progress. Throws std::invalid_argument for bad options or
// data (no labelled block, ...).
TerrainModel TrainModel(const std::vector<std::vector<BlockSample>>& maps,
                        const ClassifierOptions& options);

struct MapClassification {
  cv::Mat probabilities;        // N x class_count CV_32F (CRF: marginals, see CrfOptions inference)
  std::vector<uint8_t> labels;  // N class ids
  InferenceStats crf;           // when method is rt_crf
};

// Labels one map with "svm", "rt" or "rt_crf" (RT unaries, CRF with the model's theta and
// the inference settings of crf_options). Throws std::invalid_argument for an unknown method
// or bad features.
MapClassification ClassifyMap(const TerrainModel& model, const std::vector<BlockSample>& map,
                              const std::string& method, const CrfOptions& crf_options);

// Which blocks of an evaluation map are classified. Only blocks with a ground-truth label are
// ever scored; the choice matters for RT+CRF, where classified blocks are each other's
// neighbours.
enum class EvaluationProtocol {
  // "Service path": every block is classified, as terrain-classifier does on a live map;
  // blocks without ground truth are CRF neighbours but not scored. What the product does.
  kServicePath,
  // "Labelled-only": the blocks without ground truth are removed before classification, so
  // ground truth decides the CRF's graph. For comparison with earlier figures only.
  kLabelledOnly,
};
const char* ProtocolName(EvaluationProtocol protocol);  // "service path" | "labelled-only"

// Evaluations of "svm", "rt" and "rt_crf" (in this order; methods the model lacks are left
// out) over all maps' blocks with known labels and at least min_point_count points (blocks
// with fewer points are classified all the same under kServicePath, as the service does).
// Throws std::invalid_argument naming the map when a map has no labelled block.
std::vector<MethodEvaluation> EvaluateModel(const TerrainModel& model,
                                            const std::vector<std::vector<BlockSample>>& maps,
                                            const CrfOptions& crf_options, int min_point_count,
                                            EvaluationProtocol protocol);

}  // namespace classifier
}  // namespace terrain
