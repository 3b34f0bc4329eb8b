#include "terrain/classifier/crf.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <unordered_set>

#include "terrain/classifier/evaluation.h"
#include "terrain/core/logging.h"

namespace terrain {
namespace classifier {

namespace {

constexpr const char* kLog = "classifier.crf";
constexpr int kOffset[kNeighbourCount][3] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                             {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
constexpr int Opposite(int d) { return d ^ 1; }

BlockKey Neighbour(const BlockKey& k, int d) {
  return BlockKey{k.x + kOffset[d][0], k.y + kOffset[d][1], k.z + kOffset[d][2]};
}

double SecondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void CheckProbabilities(const cv::Mat& p, size_t rows, int class_count) {
  if (p.type() != CV_32F || p.rows != static_cast<int>(rows) || p.cols != class_count) {
    std::ostringstream s;
    s << "CRF: probabilities must be " << rows << " x " << class_count << " CV_32F, got "
      << p.rows << " x " << p.cols << " of type " << p.type();
    throw std::invalid_argument(s.str());
  }
  for (int i = 0; i < p.rows; ++i) {
    const float* row = p.ptr<float>(i);
    for (int c = 0; c < p.cols; ++c) {
      if (!std::isfinite(row[c]) || row[c] < 0.f) {
        std::ostringstream s;
        s << "CRF: probability " << c << " of block " << i << " is invalid (" << row[c] << ")";
        throw std::invalid_argument(s.str());
      }
    }
  }
}

void CheckSampleFinite(const BlockSample& b) {
  for (float v : b.mean_rgb) {
    if (!std::isfinite(v)) {
      throw std::invalid_argument("CRF: block " + ToString(b.key) + " has a non-finite mean_rgb");
    }
  }
  if (!std::isfinite(b.median_height)) {
    throw std::invalid_argument("CRF: block " + ToString(b.key) +
                                " has a non-finite median_height");
  }
}

double Unary(float probability, double min_probability) {
  return -std::log(std::max(static_cast<double>(probability), min_probability));
}


void CheckUnaries(const BlockUnaries& u, size_t rows, int class_count) {
  CheckProbabilities(u.probabilities, rows, class_count);
  if (!u.no_class.empty() && u.no_class.size() != rows) {
    throw std::invalid_argument("CRF: " + std::to_string(u.no_class.size()) +
                                " no-class probabilities for " + std::to_string(rows) + " blocks");
  }
  for (size_t i = 0; i < u.no_class.size(); ++i) {
    if (!(u.no_class[i] >= 0.f && u.no_class[i] <= 1.f)) {
      std::ostringstream s;
      s << "CRF: no-class probability of block " << i << " is invalid (" << u.no_class[i] << ")";
      throw std::invalid_argument(s.str());
    }
  }
}

float KnownOf(const BlockUnaries& u, size_t i) { return u.no_class.empty() ? 1.f : 1.f - u.no_class[i]; }

// Potts similarity exp(-beta (f_ik - f_jk)^2) of one inference feature.
double Similarity(const std::array<float, kInferenceFeatureCount>& a,
                  const std::array<float, kInferenceFeatureCount>& b, int k, double beta) {
  const double diff = static_cast<double>(a[k]) - b[k];
  return std::exp(-beta * diff * diff);
}

}  // namespace

// ---------------------------------------------------------------------------------------------
CrfParameters CrfParameters::Initial(const CrfOptions& options, int class_count) {
  CrfParameters p;
  p.theta_node.assign(static_cast<size_t>(class_count) * kObservationLevels, options.initial_theta_node());
  p.theta_edge.fill(options.initial_theta_edge());
  if (options.class_pairs()) p.theta_pair.assign(PairCount(class_count), 0.0);
  p.beta = options.beta();
  p.rgb_scale = options.rgb_scale();
  p.height_scale = options.height_scale();
  p.min_probability = options.min_probability();
  p.observation_points = options.observation_points();
  return p;
}

int CrfParameters::PairCount(int class_count) {
  return class_count * (class_count - 1) / 2 + class_count * (class_count - 1);
}

int CrfParameters::PairIndex(int L, int direction, int s, int t) {
  if (s == t) return -1;
  if (EdgeTypeOf(direction) == 0) {
    const int a = std::min(s, t), b = std::max(s, t);
    // Row-major upper triangle without the diagonal: rows 0..a-1 hold (L-1) + ... + (L-a).
    return a * (2 * L - a - 1) / 2 + (b - a - 1);
  }
  // +z (direction 4): j is above i; -z (5): j is below i.
  const int below = direction == 4 ? s : t;
  const int above = direction == 4 ? t : s;
  return L * (L - 1) / 2 + below * (L - 1) + (above < below ? above : above - 1);
}

void CrfParameters::Validate(int class_count) const {
  if (static_cast<int>(theta_node.size()) != class_count * kObservationLevels) {
    std::ostringstream s;
    s << "CRF: " << theta_node.size() << " node weights theta^N for " << class_count
      << " classes (needs " << class_count * kObservationLevels << ": poorly and well observed)";
    throw std::invalid_argument(s.str());
  }
  if (!theta_pair.empty() && static_cast<int>(theta_pair.size()) != PairCount(class_count)) {
    std::ostringstream s;
    s << "CRF: " << theta_pair.size() << " class-pair weights theta^P for " << class_count
      << " classes (needs " << PairCount(class_count) << " or none)";
    throw std::invalid_argument(s.str());
  }
  auto check = [](double v, const std::string& what) {
    if (!std::isfinite(v) || v < 0.0) {
      std::ostringstream s;
      s << "CRF: " << what << " must be finite and >= 0, got " << v;
      throw std::invalid_argument(s.str());
    }
  };
  for (size_t l = 0; l < theta_node.size(); ++l) check(theta_node[l], "theta^N[" + std::to_string(l) + "]");
  for (size_t k = 0; k < theta_edge.size(); ++k) check(theta_edge[k], "theta^E[" + std::to_string(k) + "]");
  for (size_t p = 0; p < theta_pair.size(); ++p) check(theta_pair[p], "theta^P[" + std::to_string(p) + "]");
  check(beta, "beta");
  check(rgb_scale, "rgb_scale");
  check(height_scale, "height_scale");
  if (!(min_probability > 0.0 && min_probability < 1.0)) {
    throw std::invalid_argument("CRF: min_probability must be in (0, 1), got " +
                                std::to_string(min_probability));
  }
  if (!(belief_temperature >= 0.05 && belief_temperature <= 100.0)) {
    throw std::invalid_argument("CRF: belief_temperature must be in 0.05..100, got " +
                                std::to_string(belief_temperature));
  }
  if (!(observation_points > 0.0) || !std::isfinite(observation_points)) {
    throw std::invalid_argument("CRF: observation_points must be finite and > 0, got " +
                                std::to_string(observation_points));
  }
}

std::array<float, kInferenceFeatureCount> InferenceFeatures(const BlockSample& s,
                                                            const CrfParameters& p) {
  return {static_cast<float>(p.rgb_scale * s.mean_rgb[0]),
          static_cast<float>(p.rgb_scale * s.mean_rgb[1]),
          static_cast<float>(p.rgb_scale * s.mean_rgb[2]),
          static_cast<float>(p.height_scale * s.median_height)};
}

std::vector<std::array<int32_t, kNeighbourCount>> BuildNeighbourhood(
    const std::vector<BlockSample>& samples) {
  std::unordered_map<BlockKey, int32_t, BlockKeyHash> index;
  index.reserve(samples.size() * 2);
  for (size_t i = 0; i < samples.size(); ++i) {
    if (!index.emplace(samples[i].key, static_cast<int32_t>(i)).second) {
      throw std::invalid_argument("CRF: two blocks share the key " + ToString(samples[i].key));
    }
  }
  std::vector<std::array<int32_t, kNeighbourCount>> out(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) {
    for (int d = 0; d < kNeighbourCount; ++d) {
      const auto it = index.find(Neighbour(samples[i].key, d));
      out[i][d] = it == index.end() ? -1 : it->second;
    }
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
CrfField::CrfField(int class_count, CrfParameters params, CrfOptions options)
    : class_count_(class_count), params_(std::move(params)), options_(std::move(options)),
      sum_product_(options_.inference() == SUM_PRODUCT),
      use_pair_kernel_(sum_product_ && !params_.theta_pair.empty()) {
  if (class_count_ < 2 || class_count_ > 255) {
    throw std::invalid_argument("CRF: class count must be 2..255");
  }
  params_.Validate(class_count_);
  scratch_.resize(2 * static_cast<size_t>(class_count_));
  pair_scratch_.resize(2 * static_cast<size_t>(class_count_));
}

size_t CrfField::IndexOf(const BlockKey& key) const {
  const auto it = index_.find(key);
  if (it == index_.end()) throw std::out_of_range("CRF: unknown block " + ToString(key));
  return it->second;
}

float CrfField::PottsWeight(size_t i, int d) const {
  const size_t j = static_cast<size_t>(neighbours_[i][d]);
  const int t = EdgeTypeOf(d);
  double w = 0.0;
  for (int k = 0; k < kInferenceFeatureCount; ++k) {
    w += params_.theta_edge[t * kInferenceFeatureCount + k] * Similarity(features_[i], features_[j], k, params_.beta);
  }
  return static_cast<float>(w * known_[i] * known_[j]);
}

float CrfField::PairEnergy(size_t i, int d, int s, int t) const {
  if (s == t) return 0.f;
  float e = potts_weight_[i][d];
  if (!params_.theta_pair.empty()) {
    e += edge_scale_[i][d] * static_cast<float>(params_.theta_pair[CrfParameters::PairIndex(class_count_, d, s, t)]);
  }
  return e;
}

void CrfField::Link(size_t i) {
  const size_t L = class_count_;
  for (int d = 0; d < kNeighbourCount; ++d) {
    const auto it = index_.find(Neighbour(keys_[i], d));
    if (it == index_.end()) continue;
    const size_t j = it->second;
    neighbours_[i][d] = static_cast<int32_t>(j);
    neighbours_[j][Opposite(d)] = static_cast<int32_t>(i);
    std::fill_n(messages_.begin() + (i * kNeighbourCount + d) * L, L, 0.f);
    std::fill_n(messages_.begin() + (j * kNeighbourCount + Opposite(d)) * L, L, 0.f);
  }
}

void CrfField::RecomputeEdges(size_t i) {
  for (int d = 0; d < kNeighbourCount; ++d) {
    const int32_t j = neighbours_[i][d];
    if (j < 0) continue;
    const float w = PottsWeight(i, d);  // symmetric: the same from both sides
    const float c = known_[i] * known_[j];
    potts_weight_[i][d] = w;
    potts_weight_[j][Opposite(d)] = w;
    edge_scale_[i][d] = c;
    edge_scale_[j][Opposite(d)] = c;
    if (use_pair_kernel_) {
      // Stored once per edge, at its lower end (the even direction): K(s at lower, t at upper).
      const bool lower = (d & 1) == 0;
      const size_t a = lower ? i : static_cast<size_t>(j);
      const int da = lower ? d : Opposite(d);
      float* k = &pair_kernel_[KernelOffset(a, da)];
      const int L = class_count_;
      for (int s = 0; s < L; ++s) {
        for (int t = 0; t < L; ++t) k[s * L + t] = static_cast<float>(std::exp(-static_cast<double>(PairEnergy(a, da, s, t))));
      }
    }
  }
}

void CrfField::Upsert(const std::vector<BlockSample>& samples, const BlockUnaries& unaries) {
  CheckUnaries(unaries, samples.size(), class_count_);
  for (const BlockSample& s : samples) CheckSampleFinite(s);
  const size_t L = class_count_;
  std::vector<size_t> touched, added;
  touched.reserve(samples.size());
  for (size_t n = 0; n < samples.size(); ++n) {
    const BlockSample& s = samples[n];
    size_t i;
    const auto it = index_.find(s.key);
    if (it == index_.end()) {
      i = keys_.size();
      index_.emplace(s.key, i);
      keys_.push_back(s.key);
      neighbours_.push_back({-1, -1, -1, -1, -1, -1});
      potts_weight_.push_back({});
      edge_scale_.push_back({});
      if (use_pair_kernel_) pair_kernel_.resize(keys_.size() * kKernelsPerBlock * L * L, 1.f);
      features_.push_back({});
      known_.push_back(1.f);
      unary_.resize(unary_.size() + L, 0.f);
      messages_.resize(messages_.size() + kNeighbourCount * L, 0.f);
      beliefs_.resize(beliefs_.size() + L, 0.f);
      labels_.push_back(kUnknownLabel);
      relabelled_flag_.push_back(0);
      added.push_back(i);
    } else {
      i = it->second;
    }
    features_[i] = InferenceFeatures(s, params_);
    known_[i] = KnownOf(unaries, n);
    const double q = params_.ObservationQuality(s.point_count);
    const float* p = unaries.probabilities.ptr<float>(static_cast<int>(n));
    for (size_t l = 0; l < L; ++l) {
      const double trust = params_.theta_node[l * kObservationLevels] * (1.0 - q) +
                           params_.theta_node[l * kObservationLevels + 1] * q;
      unary_[i * L + l] = static_cast<float>(trust * Unary(p[l], params_.min_probability));
    }
    touched.push_back(i);
  }
  for (size_t i : added) Link(i);
  for (size_t i : touched) RecomputeEdges(i);
}

float CrfField::SendMessage(size_t i, int d) {
  const int32_t j = neighbours_[i][d];
  if (j < 0) return 0.f;
  const size_t L = class_count_;
  const float* unary = &unary_[i * L];
  const float* in = &messages_[i * kNeighbourCount * L];
  float* h = scratch_.data();
  float* m = scratch_.data() + L;
  float min_h = std::numeric_limits<float>::infinity();
  for (size_t s = 0; s < L; ++s) {
    float v = unary[s];
    for (int e = 0; e < kNeighbourCount; ++e) {
      if (e != d) v += in[e * L + s];
    }
    h[s] = v;
    min_h = std::min(min_h, v);
  }
  for (size_t s = 0; s < L; ++s) h[s] -= min_h;  // h >= 0, min 0
  const float w = potts_weight_[i][d];
  if (params_.theta_pair.empty()) {
    if (sum_product_) {
      // m(t) = -log sum_s exp(-h(s) - w 1{s != t}) = -log(e^{-h(t)} + e^{-w} (Z - e^{-h(t)})),
      // summed in the log domain (logaddexp) so that no weight or energy under- or overflows.
      double z = 0.0;
      for (size_t s = 0; s < L; ++s) z += std::exp(-static_cast<double>(h[s]));
      for (size_t t = 0; t < L; ++t) {
        const double a = -static_cast<double>(h[t]);
        const double rest = z - std::exp(a);  // sum over s != t, >= 1 unless t is the minimum
        if (rest <= 0.0) {
          m[t] = static_cast<float>(-a);
          continue;
        }
        const double b = -static_cast<double>(w) + std::log(rest);
        const double hi = std::max(a, b);
        m[t] = static_cast<float>(-(hi + std::log1p(std::exp(std::min(a, b) - hi))));
      }
    } else {
      // Potts min-sum message: m(t) = min(h(t), min_s h(s) + w), in O(L).
      for (size_t t = 0; t < L; ++t) m[t] = std::min(h[t], w);
    }
  } else if (use_pair_kernel_ && PairKernelMessage(i, d, h, m)) {
    // m(t) from the edge's cached exp(-pair energy) (RecomputeEdges).
  } else {
    double* v = pair_scratch_.data();
    for (size_t t = 0; t < L; ++t) {
      double v_min = std::numeric_limits<double>::infinity();
      for (size_t s = 0; s < L; ++s) {
        v[s] = static_cast<double>(h[s]) + PairEnergy(i, d, static_cast<int>(s), static_cast<int>(t));
        v_min = std::min(v_min, v[s]);
      }
      if (sum_product_) {
        // -log sum_s exp(-v(s)) as v_min - log sum_s exp(-(v(s) - v_min)): the sum is >= 1.
        double acc = 0.0;
        for (size_t s = 0; s < L; ++s) acc += std::exp(-(v[s] - v_min));
        m[t] = static_cast<float>(v_min - std::log(acc));
      } else {
        m[t] = static_cast<float>(v_min);
      }
    }
  }
  float min_m = std::numeric_limits<float>::infinity();
  for (size_t t = 0; t < L; ++t) min_m = std::min(min_m, m[t]);
  const float damping = static_cast<float>(options_.damping());
  float* out = &messages_[(static_cast<size_t>(j) * kNeighbourCount + Opposite(d)) * L];
  float change = 0.f;
  for (size_t t = 0; t < L; ++t) {
    const float updated = damping * out[t] + (1.f - damping) * (m[t] - min_m);
    change = std::max(change, std::abs(updated - out[t]));
    out[t] = updated;
  }
  return change;
}

bool CrfField::PairKernelMessage(size_t i, int d, const float* h, float* m) {
  // m(t) = -log sum_s exp(-h(s) - E(s, t)) = -log sum_s exp(-h(s)) K(s, t): L exponentials per
  // message instead of L^2. h >= 0 with min 0, so the sum is >= K(argmin h, t) > 0 unless an
  // energy is beyond the double range; then the caller's log-domain loop runs instead.
  const size_t L = class_count_;
  double* e = pair_scratch_.data();
  for (size_t s = 0; s < L; ++s) e[s] = std::exp(-static_cast<double>(h[s]));
  const bool lower = (d & 1) == 0;
  const size_t j = static_cast<size_t>(neighbours_[i][d]);
  const float* k = &pair_kernel_[lower ? KernelOffset(i, d) : KernelOffset(j, Opposite(d))];
  double* acc = pair_scratch_.data() + L;
  std::fill_n(acc, L, 0.0);
  if (lower) {
    // K(s at i, t at j): row s of the edge's matrix.
    for (size_t s = 0; s < L; ++s) {
      const double es = e[s];
      const float* row = k + s * L;
      for (size_t t = 0; t < L; ++t) acc[t] += es * row[t];
    }
  } else {
    // The edge is stored at j: K(t at j, s at i), column s.
    for (size_t t = 0; t < L; ++t) {
      const float* row = k + t * L;
      double a = 0.0;
      for (size_t s = 0; s < L; ++s) a += e[s] * row[s];
      acc[t] = a;
    }
  }
  for (size_t t = 0; t < L; ++t) {
    if (!(acc[t] > 1e-300)) return false;
  }
  for (size_t t = 0; t < L; ++t) m[t] = static_cast<float>(-std::log(acc[t]));
  return true;
}

void CrfField::RecomputeLabel(size_t i) {
  const size_t L = class_count_;
  const float* in = &messages_[i * kNeighbourCount * L];
  float* b = &beliefs_[i * L];
  size_t best = 0;
  for (size_t s = 0; s < L; ++s) {
    float v = unary_[i * L + s];
    for (int e = 0; e < kNeighbourCount; ++e) v += in[e * L + s];
    b[s] = v;
    if (v < b[best]) best = s;
  }
  labels_[i] = static_cast<uint8_t>(best);
}

InferenceStats CrfField::Run(const std::vector<size_t>& region) {
  const auto start = std::chrono::steady_clock::now();
  InferenceStats stats;
  stats.nodes_inferred = region.size();
  for (int sweep = 0; sweep < options_.max_iterations(); ++sweep) {
    float change = 0.f;
    for (size_t i : region) {
      for (int d = 0; d < kNeighbourCount; d += 2) {
        if (neighbours_[i][d] < 0) continue;
        change = std::max(change, SendMessage(i, d));
        ++stats.messages;
      }
    }
    for (auto it = region.rbegin(); it != region.rend(); ++it) {
      for (int d = 1; d < kNeighbourCount; d += 2) {
        if (neighbours_[*it][d] < 0) continue;
        change = std::max(change, SendMessage(*it, d));
        ++stats.messages;
      }
    }
    stats.sweeps = sweep + 1;
    stats.max_change = change;
    if (change <= options_.tolerance()) {
      stats.converged = true;
      break;
    }
  }
  for (size_t i : region) {
    RecomputeLabel(i);
    if (!relabelled_flag_[i]) {
      relabelled_flag_[i] = 1;
      relabelled_.push_back(i);
    }
  }
  stats.seconds = SecondsSince(start);
  log::Debug(kLog) << "BP over " << region.size() << " blocks: " << stats.sweeps << " sweeps, "
                   << (stats.converged ? "converged" : "not converged") << ", max change "
                   << stats.max_change << ", " << stats.seconds << " s";
  return stats;
}

InferenceStats CrfField::InferAll() {
  std::fill(messages_.begin(), messages_.end(), 0.f);
  std::vector<size_t> region(keys_.size());
  std::iota(region.begin(), region.end(), size_t{0});
  std::sort(region.begin(), region.end(),
            [this](size_t a, size_t b) { return BlockKeyLess()(keys_[a], keys_[b]); });
  return Run(region);
}

InferenceStats CrfField::Update(const std::vector<BlockKey>& changed, int hops) {
  std::vector<int> depth(keys_.size(), -1);
  std::vector<size_t> region, frontier;
  for (const BlockKey& k : changed) {
    const auto it = index_.find(k);
    if (it == index_.end() || depth[it->second] >= 0) continue;
    depth[it->second] = 0;
    frontier.push_back(it->second);
  }
  region = frontier;
  for (int h = 0; h < hops && !frontier.empty(); ++h) {
    std::vector<size_t> next;
    for (size_t i : frontier) {
      for (int d = 0; d < kNeighbourCount; ++d) {
        const int32_t j = neighbours_[i][d];
        if (j >= 0 && depth[j] < 0) {
          depth[j] = h + 1;
          next.push_back(j);
        }
      }
    }
    region.insert(region.end(), next.begin(), next.end());
    frontier.swap(next);
  }
  // Every block: exactly InferAll (every message restarts from zero, the same sweep order).
  if (region.size() == keys_.size()) return InferAll();
  std::sort(region.begin(), region.end(),
            [this](size_t a, size_t b) { return BlockKeyLess()(keys_[a], keys_[b]); });
  // Messages between region blocks restart from zero (as in full inference, so an old labelling
  // is not locked in by its own messages); messages from outside the region are the boundary.
  const size_t L = class_count_;
  for (size_t i : region) {
    for (int d = 0; d < kNeighbourCount; ++d) {
      const int32_t j = neighbours_[i][d];
      if (j >= 0 && depth[j] >= 0) {
        std::fill_n(messages_.begin() + (i * kNeighbourCount + d) * L, L, 0.f);
      }
    }
  }
  return Run(region);
}

uint8_t CrfField::Label(const BlockKey& key) const { return labels_[IndexOf(key)]; }

std::vector<BlockKey> CrfField::TakeRelabelled() {
  std::vector<BlockKey> keys;
  keys.reserve(relabelled_.size());
  for (size_t i : relabelled_) {
    keys.push_back(keys_[i]);
    relabelled_flag_[i] = 0;
  }
  relabelled_.clear();
  return keys;
}

std::vector<float> CrfField::Probabilities(const BlockKey& key) const {
  const size_t i = IndexOf(key);
  const size_t L = class_count_;
  std::vector<float> p(L);
  const float* b = &beliefs_[i * L];
  const float mn = *std::min_element(b, b + L);
  const double inverse_temperature = 1.0 / params_.belief_temperature;
  double z = 0.0;
  for (size_t s = 0; s < L; ++s) {
    p[s] = static_cast<float>(std::exp(-(b[s] - mn) * inverse_temperature));
    z += p[s];
  }
  for (float& v : p) v = static_cast<float>(v / z);
  return p;
}

double CrfField::Energy() const {
  const size_t L = class_count_;
  double e = 0.0;
  for (size_t i = 0; i < keys_.size(); ++i) {
    if (labels_[i] == kUnknownLabel) continue;
    e += unary_[i * L + labels_[i]];
    for (int d = 0; d < kNeighbourCount; d += 2) {
      const int32_t j = neighbours_[i][d];
      if (j >= 0 && labels_[j] != kUnknownLabel) e += PairEnergy(i, d, labels_[i], labels_[j]);
    }
  }
  return e;
}

std::vector<uint8_t> InferLabels(const std::vector<BlockSample>& samples,
                                 const BlockUnaries& unaries, const CrfParameters& params,
                                 const CrfOptions& options, InferenceStats* stats) {
  std::unordered_set<BlockKey, BlockKeyHash> seen;
  for (const BlockSample& s : samples) {
    if (!seen.insert(s.key).second) {
      throw std::invalid_argument("CRF: two blocks share the key " + ToString(s.key));
    }
  }
  CrfField field(unaries.probabilities.cols, params, options);
  field.Upsert(samples, unaries);
  const InferenceStats st = field.InferAll();
  if (stats) *stats = st;
  std::vector<uint8_t> labels(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) labels[i] = field.Label(samples[i].key);
  return labels;
}

// ---------------------------------------------------------------------------------------------
// Pseudo-likelihood learning.
namespace {

// The local energy of a labelled block i for label l is linear in theta:
//   e_i(l) = (theta^N_{l,0} (1 - q_i) + theta^N_{l,1} q_i) g_i(l)
//          + sum_{t,k} theta^E_{t,k} a_i[t,k](l) + sum_p theta^P_p b_i[p](l)
// with a_i[t,k](l) = sum over neighbours j (edge type t) of c_ij phi_k(ij) d_ij(l), where the
// disagreement d_ij(l) is 1{l != s_j} for a labelled neighbour and 1 - r_j(l) for one without
// ground truth (r_j its classifier probabilities), and b the class-pair terms alike.
struct PairTerm {
  int32_t parameter;  // index into theta^P
  uint8_t label;      // l
  float value;        // coefficient of theta^P_parameter in e_i(l)
};

struct PllData {
  int class_count = 0;
  bool pairs = false;
  size_t graph_blocks = 0;
  std::vector<int> label;
  std::vector<float> g;        // n x L
  std::vector<float> q;        // n
  std::vector<float> a;        // n x (T K) x L
  std::vector<size_t> pair_offset;  // n + 1 offsets into pair_terms
  std::vector<PairTerm> pair_terms;
};

constexpr int kEdgeParameters = kEdgeTypeCount * kInferenceFeatureCount;

PllData Prepare(const std::vector<CrfTrainingMap>& maps, const CrfParameters& params) {
  PllData data;
  const int L = static_cast<int>(params.theta_node.size()) / kObservationLevels;
  data.class_count = L;
  data.pairs = !params.theta_pair.empty();
  data.pair_offset.push_back(0);
  std::vector<float> pair_dense(static_cast<size_t>(CrfParameters::PairCount(L)) * L);
  std::vector<int> pair_touched;
  for (size_t m = 0; m < maps.size(); ++m) {
    const CrfTrainingMap& map = maps[m];
    CheckUnaries(map.unaries, map.samples.size(), L);
    for (const BlockSample& s : map.samples) CheckSampleFinite(s);
    data.graph_blocks += map.samples.size();
    const auto nbr = BuildNeighbourhood(map.samples);
    std::vector<std::array<float, kInferenceFeatureCount>> f(map.samples.size());
    for (size_t i = 0; i < map.samples.size(); ++i) f[i] = InferenceFeatures(map.samples[i], params);
    for (size_t i = 0; i < map.samples.size(); ++i) {
      const uint8_t si = map.samples[i].label;
      if (si == kUnknownLabel) continue;
      if (si >= L) {
        throw std::invalid_argument("CRF learning: map " + std::to_string(m) + " block " +
                                    ToString(map.samples[i].key) + " has label " +
                                    std::to_string(si) + " outside the class ids");
      }
      data.label.push_back(si);
      const float* p = map.unaries.probabilities.ptr<float>(static_cast<int>(i));
      for (int l = 0; l < L; ++l) data.g.push_back(static_cast<float>(Unary(p[l], params.min_probability)));
      data.q.push_back(static_cast<float>(params.ObservationQuality(map.samples[i].point_count)));
      const size_t base = data.a.size();
      data.a.resize(base + static_cast<size_t>(kEdgeParameters) * L, 0.f);
      const float known_i = KnownOf(map.unaries, i);
      for (int d = 0; d < kNeighbourCount; ++d) {
        const int32_t j = nbr[i][d];
        if (j < 0) continue;
        const float c = known_i * KnownOf(map.unaries, j);
        if (c <= 0.f) continue;
        const uint8_t sj = map.samples[j].label;
        const bool labelled = sj < L;
        const float* rj = map.unaries.probabilities.ptr<float>(j);
        const int t = EdgeTypeOf(d);
        for (int k = 0; k < kInferenceFeatureCount; ++k) {
          const float phi = static_cast<float>(c * Similarity(f[i], f[j], k, params.beta));
          float* a = &data.a[base + static_cast<size_t>(t * kInferenceFeatureCount + k) * L];
          for (int l = 0; l < L; ++l) a[l] += phi * (labelled ? (l != sj ? 1.f : 0.f) : 1.f - rj[l]);
        }
        if (!data.pairs) continue;
        for (int l = 0; l < L; ++l) {
          for (int other = 0; other < L; ++other) {
            const float weight = labelled ? (other == sj ? 1.f : 0.f) : rj[other];
            const int p_index = CrfParameters::PairIndex(L, d, l, other);
            if (p_index < 0 || weight == 0.f) continue;
            float& slot = pair_dense[static_cast<size_t>(p_index) * L + l];
            if (slot == 0.f) pair_touched.push_back(p_index * L + l);
            slot += c * weight;
          }
        }
      }
      for (int idx : pair_touched) {
        float& slot = pair_dense[idx];
        if (slot != 0.f) data.pair_terms.push_back({idx / L, static_cast<uint8_t>(idx % L), slot});
        slot = 0.f;
      }
      pair_touched.clear();
      data.pair_offset.push_back(data.pair_terms.size());
    }
  }
  return data;
}

std::vector<double> Pack(const CrfParameters& p) {
  std::vector<double> t(p.theta_node);
  t.insert(t.end(), p.theta_edge.begin(), p.theta_edge.end());
  t.insert(t.end(), p.theta_pair.begin(), p.theta_pair.end());
  return t;
}

void Unpack(const std::vector<double>& t, CrfParameters* p) {
  const size_t n = p->theta_node.size();
  std::copy(t.begin(), t.begin() + n, p->theta_node.begin());
  std::copy(t.begin() + n, t.begin() + n + kEdgeParameters, p->theta_edge.begin());
  std::copy(t.begin() + n + kEdgeParameters, t.end(), p->theta_pair.begin());
}

// Mean pseudo-log-likelihood of theta; its gradient into `grad` when not null.
double Pll(const PllData& data, const std::vector<double>& theta, std::vector<double>* grad) {
  const int L = data.class_count;
  const size_t edge0 = static_cast<size_t>(L) * kObservationLevels;
  const size_t pair0 = edge0 + kEdgeParameters;
  const size_t n = data.label.size();
  if (grad) grad->assign(theta.size(), 0.0);
  std::vector<double> e(L), prob(L), trust(L);
  double sum = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const float* g = &data.g[i * L];
    const float* a = &data.a[i * kEdgeParameters * L];
    const double q = data.q[i];
    for (int l = 0; l < L; ++l) {
      trust[l] = theta[l * kObservationLevels] * (1.0 - q) + theta[l * kObservationLevels + 1] * q;
      double v = trust[l] * g[l];
      for (int p = 0; p < kEdgeParameters; ++p) v += theta[edge0 + p] * a[p * L + l];
      e[l] = v;
    }
    for (size_t t = data.pair_offset[i]; t < data.pair_offset[i + 1]; ++t) {
      const PairTerm& term = data.pair_terms[t];
      e[term.label] += theta[pair0 + term.parameter] * term.value;
    }
    const double mn = *std::min_element(e.begin(), e.end());
    double z = 0.0;
    for (int l = 0; l < L; ++l) {
      prob[l] = std::exp(-(e[l] - mn));
      z += prob[l];
    }
    const int s = data.label[i];
    sum += -(e[s] - mn) - std::log(z);
    if (!grad) continue;
    for (int l = 0; l < L; ++l) prob[l] /= z;
    // d log p(s|.) / d theta = -d e(s) + E_prob[d e]
    std::vector<double>& gr = *grad;
    for (int l = 0; l < L; ++l) {
      const double w = prob[l] - (l == s ? 1.0 : 0.0);
      gr[l * kObservationLevels] += w * (1.0 - q) * g[l];
      gr[l * kObservationLevels + 1] += w * q * g[l];
      for (int p = 0; p < kEdgeParameters; ++p) gr[edge0 + p] += w * a[p * L + l];
    }
    for (size_t t = data.pair_offset[i]; t < data.pair_offset[i + 1]; ++t) {
      const PairTerm& term = data.pair_terms[t];
      gr[pair0 + term.parameter] += (prob[term.label] - (term.label == s ? 1.0 : 0.0)) * term.value;
    }
  }
  const double inv = n > 0 ? 1.0 / static_cast<double>(n) : 0.0;
  if (grad) {
    for (double& v : *grad) v *= inv;
  }
  return sum * inv;
}

// Mean pseudo-log-likelihood minus lambda/2 |theta - prior|^2.
double Objective(const PllData& data, const std::vector<double>& theta,
                 const std::vector<double>& prior, double lambda, std::vector<double>* grad) {
  double j = Pll(data, theta, grad);
  for (size_t t = 0; t < theta.size(); ++t) {
    const double d = theta[t] - prior[t];
    j -= 0.5 * lambda * d * d;
    if (grad) (*grad)[t] -= lambda * d;
  }
  return j;
}

}  // namespace

double PseudoLogLikelihood(const std::vector<CrfTrainingMap>& maps, const CrfParameters& params) {
  params.Validate(static_cast<int>(params.theta_node.size()) / kObservationLevels);
  const PllData data = Prepare(maps, params);
  if (data.label.empty()) throw std::invalid_argument("CRF: no labelled block in the maps");
  return Pll(data, Pack(params), nullptr);
}

std::vector<double> PseudoLogLikelihoodGradient(const std::vector<CrfTrainingMap>& maps,
                                                const CrfParameters& params) {
  params.Validate(static_cast<int>(params.theta_node.size()) / kObservationLevels);
  const PllData data = Prepare(maps, params);
  if (data.label.empty()) throw std::invalid_argument("CRF: no labelled block in the maps");
  std::vector<double> grad;
  Pll(data, Pack(params), &grad);
  return grad;
}

CrfParameters LearnCrfParameters(const std::vector<CrfTrainingMap>& maps,
                                 const CrfParameters& initial, const CrfOptions& options,
                                 LearningStats* stats) {
  const auto start = std::chrono::steady_clock::now();
  const int L = static_cast<int>(initial.theta_node.size()) / kObservationLevels;
  initial.Validate(L);
  const PllData data = Prepare(maps, initial);
  if (data.label.empty()) {
    throw std::invalid_argument("CRF learning: no labelled block in the training maps");
  }
  const double lambda = options.l2_regularisation();
  const std::vector<double> prior = Pack(initial);
  std::vector<double> theta = prior, grad, next_grad;
  double objective = Objective(data, theta, prior, lambda, &grad);
  LearningStats st;
  st.labelled_blocks = data.label.size();
  st.graph_blocks = data.graph_blocks;
  st.initial_pll = Pll(data, theta, nullptr);
  double step = options.learning_rate();
  int it = 0;
  for (; it < options.learning_iterations(); ++it) {
    bool accepted = false;
    std::vector<double> next(theta.size());
    double next_objective = objective;
    for (int tries = 0; tries < 40; ++tries) {
      double ascent = 0.0;
      for (size_t t = 0; t < theta.size(); ++t) {
        next[t] = std::max(0.0, theta[t] + step * grad[t]);
        ascent += grad[t] * (next[t] - theta[t]);
      }
      next_objective = Objective(data, next, prior, lambda, &next_grad);
      if (next_objective >= objective + 1e-4 * ascent && ascent > 0.0) {
        accepted = true;
        break;
      }
      step *= 0.5;
    }
    if (!accepted) break;
    const double improvement = next_objective - objective;
    theta.swap(next);
    grad.swap(next_grad);
    objective = next_objective;
    step *= 2.0;
    if (it % 10 == 0) {
      log::Debug(kLog) << "theta learning iteration " << it << ": objective " << objective;
    }
    if (improvement < options.learning_tolerance()) {
      ++it;
      break;
    }
  }
  CrfParameters learned = initial;
  Unpack(theta, &learned);
  st.iterations = it;
  st.final_pll = Pll(data, theta, nullptr);
  st.seconds = SecondsSince(start);
  log::Info(kLog) << "learned CRF theta on " << st.labelled_blocks << " labelled of "
                  << st.graph_blocks << " blocks in " << st.iterations
                  << " iterations: pseudo-log-likelihood " << st.initial_pll << " -> "
                  << st.final_pll << " nats/block";
  if (stats) *stats = st;
  return learned;
}

double FitBeliefTemperature(const std::vector<CrfTrainingMap>& maps, const CrfParameters& params,
                            const CrfOptions& options, double* ece_before, double* ece_after) {
  // log P(l) at T = 1 of every labelled block, inferred on its whole map.
  CrfParameters at_one = params;
  at_one.belief_temperature = 1.0;
  std::vector<std::vector<double>> log_p;
  std::vector<uint8_t> truth;
  for (const CrfTrainingMap& m : maps) {
    if (m.samples.empty()) continue;
    CrfField field(m.unaries.probabilities.cols, at_one, options);
    field.Upsert(m.samples, m.unaries);
    field.InferAll();
    for (const BlockSample& s : m.samples) {
      if (s.label >= static_cast<uint8_t>(m.unaries.probabilities.cols)) continue;
      const std::vector<float> p = field.Probabilities(s.key);
      std::vector<double> lp(p.size());
      for (size_t l = 0; l < p.size(); ++l) lp[l] = std::log(std::max(static_cast<double>(p[l]), 1e-30));
      log_p.push_back(std::move(lp));
      truth.push_back(s.label);
    }
  }
  if (log_p.empty()) throw std::invalid_argument("CRF: no labelled block to fit the belief temperature on");
  // P_T(l) = P(l)^(1/T) / sum_s P(s)^(1/T).
  const auto tempered = [&](size_t i, double temperature, std::vector<double>* out) {
    const std::vector<double>& lp = log_p[i];
    const double hi = *std::max_element(lp.begin(), lp.end());
    out->resize(lp.size());
    double z = 0.0;
    for (size_t l = 0; l < lp.size(); ++l) z += ((*out)[l] = std::exp((lp[l] - hi) / temperature));
    for (double& v : *out) v /= z;
  };
  std::vector<double> p;
  const auto nll = [&](double log_t) {
    const double temperature = std::exp(log_t);
    double sum = 0.0;
    for (size_t i = 0; i < log_p.size(); ++i) {
      tempered(i, temperature, &p);
      sum -= std::log(std::max(p[truth[i]], 1e-300));
    }
    return sum / static_cast<double>(log_p.size());
  };
  // Golden-section search over log T (the NLL is convex in 1/T).
  double a = std::log(0.25), b = std::log(10.0);
  const double g = (std::sqrt(5.0) - 1.0) / 2.0;
  double x1 = b - g * (b - a), x2 = a + g * (b - a);
  double f1 = nll(x1), f2 = nll(x2);
  for (int it = 0; it < 40; ++it) {
    if (f1 < f2) {
      b = x2; x2 = x1; f2 = f1; x1 = b - g * (b - a); f1 = nll(x1);
    } else {
      a = x1; x1 = x2; f1 = f2; x2 = a + g * (b - a); f2 = nll(x2);
    }
  }
  const double temperature = std::exp(0.5 * (a + b));
  const auto ece = [&](double t) {
    const int L = static_cast<int>(log_p.front().size());
    cv::Mat probabilities(static_cast<int>(log_p.size()), L, CV_32F);
    std::vector<uint8_t> predicted(log_p.size());
    for (size_t i = 0; i < log_p.size(); ++i) {
      tempered(i, t, &p);
      float* row = probabilities.ptr<float>(static_cast<int>(i));
      for (int l = 0; l < L; ++l) row[l] = static_cast<float>(p[static_cast<size_t>(l)]);
      predicted[i] = static_cast<uint8_t>(std::max_element(p.begin(), p.end()) - p.begin());
    }
    Calibration calibration;
    calibration.Add(probabilities, predicted, truth);
    return calibration.ExpectedError();
  };
  if (ece_before) *ece_before = ece(1.0);
  if (ece_after) *ece_after = ece(temperature);
  log::Info(kLog) << "belief temperature " << temperature << " on " << log_p.size()
                  << " labelled blocks: NLL " << nll(0.0) << " -> " << nll(std::log(temperature)) << " nats/block";
  return temperature;
}

}  // namespace classifier
}  // namespace terrain
