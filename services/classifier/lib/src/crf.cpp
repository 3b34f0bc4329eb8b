#include "terrain/classifier/crf.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <unordered_set>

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

}  // namespace

// ---------------------------------------------------------------------------------------------
CrfParameters CrfParameters::Initial(const CrfOptions& options, int class_count) {
  CrfParameters p;
  p.theta_node.assign(class_count, options.initial_theta_node());
  p.theta_edge.fill(options.initial_theta_edge());
  p.beta = options.beta();
  p.rgb_scale = options.rgb_scale();
  p.height_scale = options.height_scale();
  p.min_probability = options.min_probability();
  return p;
}

void CrfParameters::Validate(int class_count) const {
  if (static_cast<int>(theta_node.size()) != class_count) {
    std::ostringstream s;
    s << "CRF: " << theta_node.size() << " node weights theta^N for " << class_count
      << " classes";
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
  for (int k = 0; k < kInferenceFeatureCount; ++k) check(theta_edge[k], "theta^E[" + std::to_string(k) + "]");
  check(beta, "beta");
  check(rgb_scale, "rgb_scale");
  check(height_scale, "height_scale");
  if (!(min_probability > 0.0 && min_probability < 1.0)) {
    throw std::invalid_argument("CRF: min_probability must be in (0, 1), got " +
                                std::to_string(min_probability));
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
    : class_count_(class_count), params_(std::move(params)), options_(std::move(options)) {
  if (class_count_ < 2 || class_count_ > 255) {
    throw std::invalid_argument("CRF: class count must be 2..255");
  }
  params_.Validate(class_count_);
  scratch_.resize(class_count_);
}

size_t CrfField::IndexOf(const BlockKey& key) const {
  const auto it = index_.find(key);
  if (it == index_.end()) throw std::out_of_range("CRF: unknown block " + ToString(key));
  return it->second;
}

float CrfField::EdgeWeight(size_t i, size_t j) const {
  double w = 0.0;
  for (int k = 0; k < kInferenceFeatureCount; ++k) {
    const double diff = static_cast<double>(features_[i][k]) - features_[j][k];
    w += params_.theta_edge[k] * std::exp(-params_.beta * diff * diff);
  }
  return static_cast<float>(w);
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
    const float w = EdgeWeight(i, j);
    edge_weight_[i][d] = w;
    edge_weight_[j][Opposite(d)] = w;
  }
}

void CrfField::Upsert(const std::vector<BlockSample>& samples, const cv::Mat& probabilities) {
  CheckProbabilities(probabilities, samples.size(), class_count_);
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
      edge_weight_.push_back({});
      features_.push_back({});
      unary_.resize(unary_.size() + L, 0.f);
      messages_.resize(messages_.size() + kNeighbourCount * L, 0.f);
      beliefs_.resize(beliefs_.size() + L, 0.f);
      labels_.push_back(kUnknownLabel);
      added.push_back(i);
    } else {
      i = it->second;
    }
    features_[i] = InferenceFeatures(s, params_);
    const float* p = probabilities.ptr<float>(static_cast<int>(n));
    for (size_t l = 0; l < L; ++l) {
      unary_[i * L + l] = static_cast<float>(params_.theta_node[l] * Unary(p[l], params_.min_probability));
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
  float min_h = std::numeric_limits<float>::infinity();
  for (size_t s = 0; s < L; ++s) {
    float v = unary[s];
    for (int e = 0; e < kNeighbourCount; ++e) {
      if (e != d) v += in[e * L + s];
    }
    h[s] = v;
    min_h = std::min(min_h, v);
  }
  // Potts min-sum message: m(t) = min(h(t), min_s h(s) + w) - min_s h(s), in O(L).
  const float w = edge_weight_[i][d];
  const float damping = static_cast<float>(options_.damping());
  float* out = &messages_[(static_cast<size_t>(j) * kNeighbourCount + Opposite(d)) * L];
  float change = 0.f;
  for (size_t t = 0; t < L; ++t) {
    const float m = std::min(h[t] - min_h, w);
    const float updated = damping * out[t] + (1.f - damping) * m;
    change = std::max(change, std::abs(updated - out[t]));
    out[t] = updated;
  }
  return change;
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
      for (int d = 0; d < kNeighbourCount; d += 2) change = std::max(change, SendMessage(i, d));
    }
    for (auto it = region.rbegin(); it != region.rend(); ++it) {
      for (int d = 1; d < kNeighbourCount; d += 2) change = std::max(change, SendMessage(*it, d));
    }
    stats.sweeps = sweep + 1;
    stats.max_change = change;
    if (change <= options_.tolerance()) {
      stats.converged = true;
      break;
    }
  }
  for (size_t i : region) RecomputeLabel(i);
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
  std::sort(region.begin(), region.end(), [this](size_t a, size_t b) { return keys_[a] < keys_[b]; });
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
  std::sort(region.begin(), region.end(), [this](size_t a, size_t b) { return keys_[a] < keys_[b]; });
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

std::vector<float> CrfField::Probabilities(const BlockKey& key) const {
  const size_t i = IndexOf(key);
  const size_t L = class_count_;
  std::vector<float> p(L);
  const float* b = &beliefs_[i * L];
  const float mn = *std::min_element(b, b + L);
  double z = 0.0;
  for (size_t s = 0; s < L; ++s) {
    p[s] = static_cast<float>(std::exp(-(b[s] - mn)));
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
      if (j >= 0 && labels_[j] != kUnknownLabel && labels_[j] != labels_[i]) {
        e += edge_weight_[i][d];
      }
    }
  }
  return e;
}

std::vector<uint8_t> InferLabels(const std::vector<BlockSample>& samples,
                                 const cv::Mat& probabilities, const CrfParameters& params,
                                 const CrfOptions& options, InferenceStats* stats) {
  std::unordered_set<BlockKey, BlockKeyHash> seen;
  for (const BlockSample& s : samples) {
    if (!seen.insert(s.key).second) {
      throw std::invalid_argument("CRF: two blocks share the key " + ToString(s.key));
    }
  }
  CrfField field(probabilities.cols, params, options);
  field.Upsert(samples, probabilities);
  const InferenceStats st = field.InferAll();
  if (stats) *stats = st;
  std::vector<uint8_t> labels(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) labels[i] = field.Label(samples[i].key);
  return labels;
}

// ---------------------------------------------------------------------------------------------
// Pseudo-likelihood learning.
namespace {

// Per labelled block: its label, g(l) = -log p(l) and A_kl = sum over labelled neighbours j
// of 1{l != s_j} exp(-beta (f_ik - f_jk)^2), so that the local energy is
// e(l) = theta^N_l g(l) + sum_k theta^E_k A_kl.
struct PllData {
  int class_count = 0;
  std::vector<int> label;
  std::vector<double> g;  // n x L
  std::vector<double> a;  // n x K x L
};

PllData Prepare(const std::vector<CrfTrainingMap>& maps, const CrfParameters& params) {
  PllData data;
  const int L = static_cast<int>(params.theta_node.size());
  data.class_count = L;
  for (size_t m = 0; m < maps.size(); ++m) {
    const CrfTrainingMap& map = maps[m];
    CheckProbabilities(map.probabilities, map.samples.size(), L);
    for (const BlockSample& s : map.samples) CheckSampleFinite(s);
    const auto nbr = BuildNeighbourhood(map.samples);
    std::vector<std::array<float, kInferenceFeatureCount>> f(map.samples.size());
    for (size_t i = 0; i < map.samples.size(); ++i) f[i] = InferenceFeatures(map.samples[i], params);
    auto known = [&](int32_t j) { return j >= 0 && map.samples[j].label < L; };
    for (size_t i = 0; i < map.samples.size(); ++i) {
      const uint8_t si = map.samples[i].label;
      if (si == kUnknownLabel) continue;
      if (si >= L) {
        throw std::invalid_argument("CRF learning: map " + std::to_string(m) + " block " +
                                    ToString(map.samples[i].key) + " has label " +
                                    std::to_string(si) + " outside the class ids");
      }
      data.label.push_back(si);
      const float* p = map.probabilities.ptr<float>(static_cast<int>(i));
      for (int l = 0; l < L; ++l) data.g.push_back(Unary(p[l], params.min_probability));
      const size_t base = data.a.size();
      data.a.resize(base + kInferenceFeatureCount * L, 0.0);
      for (int d = 0; d < kNeighbourCount; ++d) {
        const int32_t j = nbr[i][d];
        if (!known(j)) continue;
        const int sj = map.samples[j].label;
        for (int k = 0; k < kInferenceFeatureCount; ++k) {
          const double diff = static_cast<double>(f[i][k]) - f[j][k];
          const double phi = std::exp(-params.beta * diff * diff);
          for (int l = 0; l < L; ++l) {
            if (l != sj) data.a[base + k * L + l] += phi;
          }
        }
      }
    }
  }
  return data;
}


std::vector<double> Pack(const CrfParameters& p) {
  std::vector<double> t(p.theta_node);
  t.insert(t.end(), p.theta_edge.begin(), p.theta_edge.end());
  return t;
}

void Unpack(const std::vector<double>& t, CrfParameters* p) {
  const size_t L = p->theta_node.size();
  std::copy(t.begin(), t.begin() + L, p->theta_node.begin());
  std::copy(t.begin() + L, t.end(), p->theta_edge.begin());
}

// Mean pseudo-log-likelihood of theta; its gradient into `grad` when not null.
double Pll(const PllData& data, const std::vector<double>& theta, std::vector<double>* grad) {
  const int L = data.class_count;
  const int K = kInferenceFeatureCount;
  const size_t n = data.label.size();
  if (grad) grad->assign(theta.size(), 0.0);
  std::vector<double> e(L), q(L);
  double sum = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double* g = &data.g[i * L];
    const double* a = &data.a[i * K * L];
    double mn = std::numeric_limits<double>::infinity();
    for (int l = 0; l < L; ++l) {
      double v = theta[l] * g[l];
      for (int k = 0; k < K; ++k) v += theta[L + k] * a[k * L + l];
      e[l] = v;
      mn = std::min(mn, v);
    }
    double z = 0.0;
    for (int l = 0; l < L; ++l) {
      q[l] = std::exp(-(e[l] - mn));
      z += q[l];
    }
    const int s = data.label[i];
    sum += -(e[s] - mn) - std::log(z);
    if (!grad) continue;
    for (int l = 0; l < L; ++l) q[l] /= z;
    // d log p(s|.) / d theta = -d e(s) + E_q[d e]
    for (int l = 0; l < L; ++l) (*grad)[l] += q[l] * g[l];
    (*grad)[s] -= g[s];
    for (int k = 0; k < K; ++k) {
      double expected = 0.0;
      for (int l = 0; l < L; ++l) expected += q[l] * a[k * L + l];
      (*grad)[L + k] += expected - a[k * L + s];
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
  params.Validate(static_cast<int>(params.theta_node.size()));
  const PllData data = Prepare(maps, params);
  if (data.label.empty()) throw std::invalid_argument("CRF: no labelled block in the maps");
  return Pll(data, Pack(params), nullptr);
}

CrfParameters LearnCrfParameters(const std::vector<CrfTrainingMap>& maps,
                                 const CrfParameters& initial, const CrfOptions& options,
                                 LearningStats* stats) {
  const auto start = std::chrono::steady_clock::now();
  const int L = static_cast<int>(initial.theta_node.size());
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
  log::Info(kLog) << "learned CRF theta on " << st.labelled_blocks << " blocks in "
                  << st.iterations << " iterations: pseudo-log-likelihood " << st.initial_pll
                  << " -> " << st.final_pll << " nats/block";
  if (stats) *stats = st;
  return learned;
}

}  // namespace classifier
}  // namespace terrain
