#pragma once
// Conditional random field over adjacent blocks (paper eqs. 8-10) with loopy belief propagation,
// run on the graph the service sees: every block of the map, with or without ground truth.
//
// Graph: the 6-neighbourhood in 3-D (blocks whose keys differ by 1 along exactly one axis,
// i.e. that share a face). Face neighbours are the blocks whose surfaces actually touch; the
// 26-neighbourhood would add 20 diagonal edges per block (4x the message work) and couple
// blocks that only share a corner, e.g. across a wall's edge. An edge is horizontal (x or y
// faces) or vertical (z faces): the two types have their own weights, because a block on top
// of another (a wall's courses, a trunk) relates to it differently than a block beside it.
//
// Model (energy form; p(s | f) = exp(-E(s)) / Z):
//   E(s) = sum_i (theta^N_{s_i,0} (1 - q_i) + theta^N_{s_i,1} q_i) g(s_i, f_i)
//        + sum_{(i,j)} c_ij [ 1{s_i != s_j} sum_k theta^E_{t(ij),k} exp(-beta (f^E_ik - f^E_jk)^2)
//                             + theta^P_{t(ij)}(s_i, s_j) ]
//   g(s_i, f_i) = -log max(p(s_i | f_i), min_probability)         (eq. 9)
//   q_i  = n_i / (n_i + observation_points)   how well block i was observed (n_i its points)
//   c_ij = (1 - v_i)(1 - v_j)                 v = P(the block is of no known class)
// The first line is eq. 9 with a trust theta^N per class (the paper's theta^N_l) split into a
// weight for poorly and one for well observed blocks: a block seen by a few points has a noisy
// histogram and should follow its neighbours more. The Potts term is eq. 10 with theta^E per
// inference feature k in {R, G, B, h} (and edge type t). theta^P (optional, class_pairs) is a
// learned penalty per ordered class pair and edge type (0 for equal classes): which classes
// meet (trunks stand on grass, not on walls); horizontal pairs are symmetric, vertical ones are
// "s_i below s_j". c_ij switches the pairwise terms off next to blocks that belong to no known
// class (no-class detector of the model, NoClassOptions): in the simulator's maps the plain
// around the scene, in real maps what the labellers left unlabelled because it fit no class.
// Such a block says nothing about which class its neighbour is; without c_ij the classifier's
// guess for it (e.g. "pavement" for the brown plain) was smoothed into the scene's border.
// This is eq. 8 with the signs of theta folded in: the paper writes exp{+sum theta g + ...},
// which with g = -log p needs negative thetas; we keep theta >= 0 and put the minus in front.
//
// Inference features f^E = [rgb_scale * R, rgb_scale * G, rgb_scale * B, height_scale * h] with
// RGB the block's mean colour in 0..255 and h its median height [m]; beta (0.05) multiplies
// the squared differences of these scaled values. Defaults: rgb_scale 0.3 (a colour step of
// 10 in 0..255 units gives exp(-0.45); chosen by cross-validation on training scenes),
// height_scale 100 [1/m] (centimetres).
//
// Inference: loopy belief propagation in log space, sum-product by default (CrfOptions
// inference): the beliefs approximate the marginals p(s_i | f), which the block's published
// probabilities are and the grid and eq. 11 use as P(c), and the label is the most probable
// class of each block's marginal (the estimator that maximises the expected number of
// correctly labelled blocks). MAX_PRODUCT gives the MAP labelling and max-marginals instead.
// Potts-only messages cost O(L), with class pairs O(L^2).
// Scheduling (tree-reparametrisation style, as in Wainwright's TRP / Kolmogorov's TRW-S):
// messages are updated sequentially, in place, in sweeps; a sweep is a forward pass over the
// blocks in lexicographic (z, y, x) order sending to the +x, +y, +z neighbours, then a backward
// pass in reverse order sending to the -x, -y, -z neighbours. Every chain of blocks along an
// axis is monotonic in that order, so each sweep is an exact forward-backward pass on every
// such chain (a spanning set of trees) using the latest messages from the other chains.
// (TRW's edge-appearance weights are not used.) Damping m = d m_old + (1 - d) m_new; stop when
// no message entry changes by more than the tolerance in a sweep, or after max_iterations.
//
// Learning: theta maximises the mean pseudo-log-likelihood over the labelled blocks of labelled
// maps, sum_i log p(s_i | s_N(i), f) (exact and concave in theta, unlike the BP-approximated
// likelihood), minus a Gaussian prior lambda/2 |theta - theta_0|^2 centred at the initial
// theta (theta^P at 0), by projected gradient ascent (theta >= 0) with an Armijo backtracking
// line search. The graph is the service's: every block of the training maps is in it; a
// neighbour without ground truth enters with its expected disagreement under the classifier's
// (cross-fitted) probabilities, E_r[1{l != s_j}] = 1 - r_j(l), instead of a known label.
// beta is not learned (the paper tuned it by hand).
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
constexpr int kEdgeTypeCount = 2;          // horizontal (x, y faces), vertical (z faces)
constexpr int kObservationLevels = 2;      // unary weight of poorly / well observed blocks

struct CrfParameters {
  // theta^N: [l * kObservationLevels + a] for class l, a = 0 poorly, 1 well observed; >= 0.
  std::vector<double> theta_node;
  // theta^E: [t * kInferenceFeatureCount + k] for edge type t and inference feature k; >= 0.
  std::array<double, kEdgeTypeCount * kInferenceFeatureCount> theta_edge{};
  // theta^P: empty (Potts only) or PairCount(L) values >= 0, see PairIndex.
  std::vector<double> theta_pair;
  double beta = 0.05;            // [1/feature^2] on the scaled features
  double rgb_scale = 0.3;        // f^E = rgb_scale * RGB (0..255)
  double height_scale = 100.0;   // f^E = height_scale * h [1/m]
  double min_probability = 1e-3;  // clamp before -log p
  double observation_points = 200.0;  // [points] n at which q = 1/2
  // [1] temperature T of the published probabilities: P(l) proportional to exp(-b(l) / T) for
  // the beliefs b (marginals at T = 1). Loopy BP double-counts evidence around the graph's
  // cycles and its marginals are over-confident; T > 1 is fitted on the cross-fitted training
  // maps (FitBeliefTemperature). Labels do not depend on it. 0.05..100.
  double belief_temperature = 1.0;

  // theta from the options' initial values, beta and scales from the options; theta^P sized
  // (zeros) when options.class_pairs().
  static CrfParameters Initial(const CrfOptions& options, int class_count);
  // Throws std::invalid_argument naming the bad value (negative or non-finite theta, a wrong
  // number of values, ...).
  void Validate(int class_count) const;

  // Number of theta^P values for L classes: L(L-1)/2 horizontal + L(L-1) vertical.
  static int PairCount(int class_count);
  // Index into theta_pair of (s at block i, t at its neighbour j in `direction` 0..5), or -1
  // when s == t. Horizontal pairs are unordered; vertical ones ordered (below, above).
  static int PairIndex(int class_count, int direction, int s, int t);
  // Observation quality q of a block with n points, 0..1.
  double ObservationQuality(uint32_t points) const {
    return static_cast<double>(points) / (static_cast<double>(points) + observation_points);
  }
};

// Edge type of a neighbour direction (0..5): 0 horizontal, 1 vertical.
constexpr int EdgeTypeOf(int direction) { return direction >= 4 ? 1 : 0; }

// Scaled inference features f^E of a block.
std::array<float, kInferenceFeatureCount> InferenceFeatures(const BlockSample& sample,
                                                            const CrfParameters& params);

// For every sample, the index of its neighbour in each direction (+x, -x, +y, -y, +z, -z),
// or -1. Throws std::invalid_argument naming the key if two samples share a key.
std::vector<std::array<int32_t, kNeighbourCount>> BuildNeighbourhood(
    const std::vector<BlockSample>& samples);

// What the per-block classifiers say of a set of blocks: the CRF's unary input.
struct BlockUnaries {
  cv::Mat probabilities;        // N x L CV_32F, p(s | f) of the classifier (RT)
  std::vector<float> no_class;  // N values P(no known class) in 0..1, or empty (all 0)
};

struct InferenceStats {
  int sweeps = 0;            // BP sweeps run
  bool converged = false;    // max message change fell below the tolerance
  double max_change = 0.0;   // largest message change of the last sweep [energy]
  size_t nodes_inferred = 0;  // blocks whose messages were updated and labels recomputed
  size_t messages = 0;        // messages computed (edge directions x sweeps): the work done
  double seconds = 0.0;      // wall time [s]
};

// A CRF over a map that grows and changes: blocks are inserted or replaced, and only the
// changed region is re-inferred. Not thread-safe.
class CrfField {
 public:
  CrfField(int class_count, CrfParameters params, CrfOptions options);

  // Inserts the samples, or replaces blocks with the same key (keys, unaries, observation and
  // inference features). Messages of new edges start at zero; labels are not recomputed until
  // InferAll / Update. Throws std::invalid_argument on a size mismatch or non-finite values.
  void Upsert(const std::vector<BlockSample>& samples, const BlockUnaries& unaries);
  void Upsert(const std::vector<BlockSample>& samples, const cv::Mat& probabilities) {
    Upsert(samples, BlockUnaries{probabilities, {}});
  }

  // Full inference from zero messages over all blocks.
  InferenceStats InferAll();
  // Incremental inference: the blocks within `hops` 6-neighbourhood steps of a changed block
  // (unknown keys are ignored) are re-inferred: messages between region blocks restart from
  // zero, messages sent into the region by blocks outside it are kept fixed (the boundary
  // condition), messages from the region to outside blocks are refreshed. Labels of blocks
  // outside the region are not changed. A region of every block is InferAll.
  InferenceStats Update(const std::vector<BlockKey>& changed, int hops);
  InferenceStats Update(const std::vector<BlockKey>& changed) {
    return Update(changed, options_.update_hops());
  }

  size_t size() const { return keys_.size(); }
  int class_count() const { return class_count_; }
  bool Contains(const BlockKey& key) const { return index_.count(key) != 0; }
  // Label of a block (sum-product: the most probable class of its marginal; max-product: the
  // MAP label); throws std::out_of_range naming the key if it is not in the field.
  uint8_t Label(const BlockKey& key) const;
  // Normalised exp(-belief) of a block (class_count values summing to 1): the marginal with
  // sum-product, the max-marginal with max-product.
  std::vector<float> Probabilities(const BlockKey& key) const;
  // The blocks whose label and probabilities were recomputed (InferAll / Update) since the
  // last call, each once, in no particular order; the list is cleared. Blocks not in it still
  // have the label and probabilities they had at the last call.
  std::vector<BlockKey> TakeRelabelled();
  // CRF energy E(s) of the current labelling (for diagnostics and tests).
  double Energy() const;
  const CrfParameters& parameters() const { return params_; }

 private:
  size_t IndexOf(const BlockKey& key) const;
  void Link(size_t i);
  void RecomputeEdges(size_t i);
  float PottsWeight(size_t i, int direction) const;
  float PairEnergy(size_t i, int direction, int s, int t) const;  // pairwise energy of (s at i, t at j)
  InferenceStats Run(const std::vector<size_t>& region);  // region sorted in (z, y, x) order
  float SendMessage(size_t i, int direction);  // returns the largest change
  // Sum-product class-pair message from the cached kernel into m; false (m unusable) when an
  // entry underflowed.
  bool PairKernelMessage(size_t i, int direction, const float* h, float* m);
  static constexpr int kKernelsPerBlock = 3;  // +x, +y, +z: each edge once, at its lower end
  size_t KernelOffset(size_t i, int even_direction) const {
    return (i * kKernelsPerBlock + static_cast<size_t>(even_direction / 2)) *
           static_cast<size_t>(class_count_) * static_cast<size_t>(class_count_);
  }
  void RecomputeLabel(size_t i);

  int class_count_;
  CrfParameters params_;
  CrfOptions options_;
  bool sum_product_;
  bool use_pair_kernel_;  // sum-product with class pairs: messages use pair_kernel_
  std::vector<BlockKey> keys_;
  std::unordered_map<BlockKey, size_t, BlockKeyHash> index_;
  std::vector<std::array<int32_t, kNeighbourCount>> neighbours_;
  std::vector<std::array<float, kNeighbourCount>> potts_weight_;  // c_ij * sum_k theta^E phi_k
  std::vector<std::array<float, kNeighbourCount>> edge_scale_;    // c_ij
  std::vector<std::array<float, kInferenceFeatureCount>> features_;
  std::vector<float> known_;     // 1 - v_i
  std::vector<float> unary_;     // size() x L: theta^N_l(q_i) g(l, f_i)
  std::vector<float> messages_;  // size() x 6 x L: message from neighbour d into node i
  std::vector<float> scratch_;
  std::vector<double> pair_scratch_;  // class-pair message: 2 L values
  // Per block and +x / +y / +z edge: L x L exp(-pair energy) of (s at the block, t at its
  // neighbour), i.e. exp(-w 1{s != t} - c theta^P(s, t)) - fixed by the two blocks' features,
  // not by the sweep (RecomputeEdges). Sum-product with class pairs only (use_pair_kernel_).
  std::vector<float> pair_kernel_;
  std::vector<uint8_t> labels_;
  std::vector<size_t> relabelled_;       // TakeRelabelled: indices, each once
  std::vector<uint8_t> relabelled_flag_;  // per block: in relabelled_
  std::vector<float> beliefs_;   // size() x L, valid after inference
};

// Full CRF inference on one map: labels in sample order (and stats if asked).
std::vector<uint8_t> InferLabels(const std::vector<BlockSample>& samples,
                                 const BlockUnaries& unaries, const CrfParameters& params,
                                 const CrfOptions& options, InferenceStats* stats = nullptr);
inline std::vector<uint8_t> InferLabels(const std::vector<BlockSample>& samples,
                                        const cv::Mat& probabilities, const CrfParameters& params,
                                        const CrfOptions& options, InferenceStats* stats = nullptr) {
  return InferLabels(samples, BlockUnaries{probabilities, {}}, params, options, stats);
}

// One map for learning: all its blocks (labels = ground truth, 255 where unknown) and the
// classifier's (cross-fitted) unaries for them.
struct CrfTrainingMap {
  std::vector<BlockSample> samples;
  BlockUnaries unaries;
};

// Mean pseudo-log-likelihood per labelled block [nats/block] (no regularisation).
double PseudoLogLikelihood(const std::vector<CrfTrainingMap>& maps, const CrfParameters& params);
// Its gradient with respect to theta^N, theta^E, theta^P, concatenated in that order (what
// LearnCrfParameters ascends; for tests and diagnostics) [nats/block per unit of theta].
std::vector<double> PseudoLogLikelihoodGradient(const std::vector<CrfTrainingMap>& maps,
                                                const CrfParameters& params);

struct LearningStats {
  double initial_pll = 0.0;  // mean pseudo-log-likelihood with the initial theta [nats/block]
  double final_pll = 0.0;    // with the learned theta [nats/block]
  int iterations = 0;
  size_t labelled_blocks = 0;
  size_t graph_blocks = 0;   // blocks of the learning graphs, labelled or not
  double seconds = 0.0;      // [s]
  // Filled by TrainModel, on the learning maps' labelled blocks with the cross-fitted unaries,
  // every block of the maps classified (an estimate of accuracy on unseen tiles; 0..1, -1 = not
  // computed): the unaries' argmax (RT alone) and the learned CRF's labels. A CRF below RT
  // here means theta is unusable.
  double unary_accuracy = -1.0;
  double crf_accuracy = -1.0;
  // Filled by TrainModel: expected calibration error of the CRF's published probabilities on
  // the same blocks, at T = 1 and at the fitted belief_temperature (0..1, -1 = not computed).
  double ece_at_unit_temperature = -1.0;
  double ece = -1.0;
};

// The temperature T (0.25..10) minimising the mean negative log-likelihood of the labelled
// blocks' ground truth under the published probabilities of `params` with T, every block of
// each map inferred (the service graph). `ece_before` / `ece_after` (optional): the expected
// calibration error at T = 1 and at the fitted T. Throws std::invalid_argument when no map has
// a labelled block.
double FitBeliefTemperature(const std::vector<CrfTrainingMap>& maps, const CrfParameters& params,
                            const CrfOptions& options, double* ece_before = nullptr,
                            double* ece_after = nullptr);

// Maximises the pseudo-log-likelihood from `initial` (see the header comment).
// Throws std::invalid_argument when no map has a labelled block.
CrfParameters LearnCrfParameters(const std::vector<CrfTrainingMap>& maps,
                                 const CrfParameters& initial, const CrfOptions& options,
                                 LearningStats* stats = nullptr);

}  // namespace classifier
}  // namespace terrain
