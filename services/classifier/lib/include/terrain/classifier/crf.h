#pragma once
// Conditional random field over adjacent blocks (paper eqs. 8-10) with loopy belief propagation.
//
// Graph: the 6-neighbourhood in 3-D (blocks whose keys differ by 1 along exactly one axis,
// i.e. that share a face). Face neighbours are the blocks whose surfaces actually touch; the
// 26-neighbourhood would add 20 diagonal edges per block (4x the message work) and couple
// blocks that only share a corner, e.g. across a wall's edge.
//
// Model (energy form; p(s | f) = exp(-E(s)) / Z):
//   E(s) = sum_i theta^N_{s_i} g(s_i, f_i)
//        + sum_{(i,j)} 1{s_i != s_j} sum_k theta^E_k exp(-beta (f^E_ik - f^E_jk)^2)
//   g(s_i, f_i) = -log max(p(s_i | f_i), min_probability)         (eq. 9)
// This is eq. 8 with the signs of theta folded in: the paper writes exp{+sum theta g + ...},
// which with g = -log p needs negative thetas; we keep theta >= 0 and put the minus in front.
// theta^N has one weight per label (g_l(s_i, f_i) = 1{s_i = l} g(l, f_i)), theta^E one per
// inference feature k in {R, G, B, h}.
//
// Inference features f^E = [rgb_scale * R, rgb_scale * G, rgb_scale * B, height_scale * h] with
// RGB the block's mean colour in 0..255 and h its median height [m]; beta (0.05) multiplies
// the squared differences of these scaled values. Defaults: rgb_scale 0.3 (a colour step of
// 10 in 0..255 units gives exp(-0.45); chosen by cross-validation on training scenes),
// height_scale 100 [1/m] (centimetres).
//
// Inference: max-product loopy BP in log space (min-sum on energies; Potts messages in O(L)).
// Scheduling (tree-reparametrisation style, as in Wainwright's TRP / Kolmogorov's TRW-S):
// messages are updated sequentially, in place, in sweeps; a sweep is a forward pass over the
// blocks in lexicographic (z, y, x) order sending to the +x, +y, +z neighbours, then a backward
// pass in reverse order sending to the -x, -y, -z neighbours. Every chain of blocks along an
// axis is monotonic in that order, so each sweep is an exact forward-backward pass on every
// such chain (a spanning set of trees) using the latest messages from the other chains.
// (TRW's edge-appearance weights are not used: this is ordinary max-product with that
// schedule.) Damping m = d m_old + (1 - d) m_new; stop when no message entry changes by more
// than the tolerance in a sweep, or after max_iterations sweeps. MAP label = argmin of the
// belief b_i(s) = theta^N_s g(s, f_i) + sum of incoming messages; normalised exp(-b_i) are
// reported as the block's (max-marginal) probabilities.
//
// Learning: theta maximises the mean pseudo-log-likelihood over the labelled blocks of labelled
// maps, sum_i log p(s_i | s_N(i), f) (exact and concave in theta, unlike the BP-approximated
// likelihood), minus a Gaussian prior lambda/2 |theta - theta_0|^2 centred at the initial
// theta (see CrfOptions::l2_regularisation for why the prior is needed), by projected gradient
// ascent (theta >= 0) with an Armijo backtracking line search (step doubled after an accepted
// step, halved on rejection). Unlabelled blocks (label 255) are neither terms of the sum nor
// neighbours in it. beta is not learned (the paper tuned it by hand).
#include <array>
#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include <opencv2/core.hpp>

#include "services/classifier/lib/classifier_options.pb.h"
#include "terrain/classifier/features.h"

namespace terrain {
namespace classifier {

constexpr int kInferenceFeatureCount = 4;  // mean R, G, B, median height
constexpr int kNeighbourCount = 6;         // +x, -x, +y, -y, +z, -z

struct CrfParameters {
  std::vector<double> theta_node;                        // theta^N_l per class id, >= 0
  std::array<double, kInferenceFeatureCount> theta_edge{};  // theta^E_k (R, G, B, h), >= 0
  double beta = 0.05;            // [1/feature^2] on the scaled features
  double rgb_scale = 0.3;        // f^E = rgb_scale * RGB (0..255)
  double height_scale = 100.0;   // f^E = height_scale * h [1/m]
  double min_probability = 1e-3;  // clamp before -log p

  // theta from the options' initial values, beta and scales from the options.
  static CrfParameters Initial(const CrfOptions& options, int class_count);
  // Throws std::invalid_argument naming the bad value (negative or non-finite theta, ...).
  void Validate(int class_count) const;
};

// Scaled inference features f^E of a block.
std::array<float, kInferenceFeatureCount> InferenceFeatures(const BlockSample& sample,
                                                            const CrfParameters& params);

// For every sample, the index of its neighbour in each direction (+x, -x, +y, -y, +z, -z),
// or -1. Throws std::invalid_argument naming the key if two samples share a key.
std::vector<std::array<int32_t, kNeighbourCount>> BuildNeighbourhood(
    const std::vector<BlockSample>& samples);

struct InferenceStats {
  int sweeps = 0;            // BP sweeps run
  bool converged = false;    // max message change fell below the tolerance
  double max_change = 0.0;   // largest message change of the last sweep [energy]
  size_t nodes_inferred = 0;  // blocks whose messages were updated and labels recomputed
  double seconds = 0.0;      // wall time [s]
};

// A CRF over a map that grows and changes: blocks are inserted or replaced, and only the
// changed region is re-inferred. Not thread-safe.
class CrfField {
 public:
  CrfField(int class_count, CrfParameters params, CrfOptions options);

  // Inserts the samples, or replaces blocks with the same key (keys, probabilities and
  // inference features). probabilities: samples.size() x class_count CV_32F (classifier output).
  // Messages of new edges start at zero; labels are not recomputed until InferAll / Update.
  // Throws std::invalid_argument on a size mismatch or non-finite values.
  void Upsert(const std::vector<BlockSample>& samples, const cv::Mat& probabilities);

  // Full inference from zero messages over all blocks.
  InferenceStats InferAll();
  // Incremental inference: the blocks within `hops` 6-neighbourhood steps of a changed block
  // (unknown keys are ignored) are re-inferred: messages between region blocks restart from
  // zero, messages sent into the region by blocks outside it are kept fixed (the boundary
  // condition), messages from the region to outside blocks are refreshed. Labels of blocks
  // outside the region are not changed.
  InferenceStats Update(const std::vector<BlockKey>& changed, int hops);
  InferenceStats Update(const std::vector<BlockKey>& changed) {
    return Update(changed, options_.update_hops());
  }

  size_t size() const { return keys_.size(); }
  int class_count() const { return class_count_; }
  bool Contains(const BlockKey& key) const { return index_.count(key) != 0; }
  // MAP label of a block; throws std::out_of_range naming the key if it is not in the field.
  uint8_t Label(const BlockKey& key) const;
  // Normalised exp(-belief) of a block (class_count values summing to 1).
  std::vector<float> Probabilities(const BlockKey& key) const;
  // CRF energy E(s) of the current MAP labelling (for diagnostics and tests).
  double Energy() const;
  const CrfParameters& parameters() const { return params_; }

 private:
  size_t IndexOf(const BlockKey& key) const;
  void Link(size_t i);
  void RecomputeEdges(size_t i);
  float EdgeWeight(size_t i, size_t j) const;
  InferenceStats Run(const std::vector<size_t>& region);  // region sorted in (z, y, x) order
  float SendMessage(size_t i, int direction);  // returns the largest change
  void RecomputeLabel(size_t i);

  int class_count_;
  CrfParameters params_;
  CrfOptions options_;
  std::vector<BlockKey> keys_;
  std::unordered_map<BlockKey, size_t, BlockKeyHash> index_;
  std::vector<std::array<int32_t, kNeighbourCount>> neighbours_;
  std::vector<std::array<float, kNeighbourCount>> edge_weight_;  // Potts weight per edge
  std::vector<std::array<float, kInferenceFeatureCount>> features_;
  std::vector<float> unary_;     // size() x L: theta^N_l g(l, f_i)
  std::vector<float> messages_;  // size() x 6 x L: message from neighbour d into node i
  std::vector<float> scratch_;
  std::vector<uint8_t> labels_;
  std::vector<float> beliefs_;   // size() x L, valid after inference
};

// Full CRF inference on one map: MAP labels in sample order (and stats if asked).
std::vector<uint8_t> InferLabels(const std::vector<BlockSample>& samples,
                                 const cv::Mat& probabilities, const CrfParameters& params,
                                 const CrfOptions& options, InferenceStats* stats = nullptr);

// One labelled map for learning: its blocks (labels = ground truth) and the classifier's
// probabilities for them (samples.size() x class_count CV_32F).
struct CrfTrainingMap {
  std::vector<BlockSample> samples;
  cv::Mat probabilities;
};

// Mean pseudo-log-likelihood per labelled block [nats/block] (no regularisation).
double PseudoLogLikelihood(const std::vector<CrfTrainingMap>& maps, const CrfParameters& params);

struct LearningStats {
  double initial_pll = 0.0;  // mean pseudo-log-likelihood with the initial theta [nats/block]
  double final_pll = 0.0;    // with the learned theta [nats/block]
  int iterations = 0;
  size_t labelled_blocks = 0;
  double seconds = 0.0;      // [s]
  // Filled by TrainModel, on the learning maps' labelled blocks with the cross-fitted unaries
  // (an estimate of accuracy on unseen tiles; 0..1, -1 = not computed): the unaries' argmax
  // (RT alone) and the learned CRF's MAP labels. A CRF below RT here means theta is unusable.
  double unary_accuracy = -1.0;
  double crf_accuracy = -1.0;
};

// Maximises the pseudo-log-likelihood from `initial` (see the header comment).
// Throws std::invalid_argument when no map has a labelled block.
CrfParameters LearnCrfParameters(const std::vector<CrfTrainingMap>& maps,
                                 const CrfParameters& initial, const CrfOptions& options,
                                 LearningStats* stats = nullptr);

}  // namespace classifier
}  // namespace terrain
