#pragma once
// Trained models on disk, training sets from labelled maps, and the train / classify /
// evaluate pipeline the command line and the service share.
//
// A model directory holds
//   rt.yml.gz    the Random Trees forest, cv::ml format (cv::ml::RTrees::save)
//   svm.yml.gz   the one-vs-rest RBF SVMs and the feature standardisation (cv::FileStorage)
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

constexpr int kModelFormatVersion = 1;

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

// Trains RT and SVM on all maps, then the CRF theta on cross-fitted RT probabilities (see
// CrfOptions::unary_folds), logging progress. Throws std::invalid_argument for bad options or
// data (no labelled block, ...).
TerrainModel TrainModel(const std::vector<std::vector<BlockSample>>& maps,
                        const ClassifierOptions& options);

struct MapClassification {
  cv::Mat probabilities;        // N x class_count CV_32F (CRF: normalised max-marginals)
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
enum class UnlabelledBlocks {
  // The evaluated map is its labelled blocks, as in CRF learning (the pseudo-likelihood has no
  // unlabelled terms or neighbours). In simulator maps the unlabelled blocks are the apron,
  // the featureless plain around the scene that the camera sees over the world's edge; it
  // is no terrain class and would smooth its label into the scene's border blocks.
  kLeftOut,
  // Every block is classified, as terrain-classifier does on a live map; unlabelled blocks are
  // neighbours in the CRF but not scored. For partly hand-labelled real maps, whose
  // unlabelled blocks are real terrain.
  kClassified,
};

// Evaluations of "svm", "rt" and "rt_crf" (in this order; methods the model lacks are left
// out) over all maps' blocks with known labels and at least min_point_count points.
std::vector<std::pair<std::string, Evaluation>> EvaluateModel(
    const TerrainModel& model, const std::vector<std::vector<BlockSample>>& maps,
    const CrfOptions& crf_options, int min_point_count, UnlabelledBlocks unlabelled);

}  // namespace classifier
}  // namespace terrain
