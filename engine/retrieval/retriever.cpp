// Selection of each target's regions and the matcher's targets over a corpus in memory
// (paper Sec. 5: "distinction", "random", "likelihood" and "saliency" selections, Table I;
// likelihood after Shilane & Funkhouser's Gaussian of all descriptors, saliency after Lee,
// Varshney & Jacobs 2005 at the region centres; strict distinction distinction/strict.h).
#include <Eigen/Cholesky>
#include <Eigen/Dense>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <limits>

#include "retrieval/retriever.h"
#include "util/failure.h"
#include "util/norms.h"
#include "util/parallel.h"
#include "util/random.h"
#include "util/sha256.h"
#include "util/text.h"

namespace distinct::detail {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr float kInfF = std::numeric_limits<float>::infinity();
}  // namespace

std::size_t RetrievalCorpus::scale_of(double s) const {
  for (std::size_t i = 0; i < scales.size(); ++i)
    if (std::fabs(scales[i] - s) < 1e-9) return i;
  std::string have;
  for (double x : scales) have += (have.empty() ? "" : ", ") + number_text(x);
  fail(ErrorCode::invalid_argument, "no scale " + number_text(s) + " among the descriptors' scales (" + have + ")");
}

double random_score(std::uint64_t seed, std::uint64_t mesh_key, std::size_t point) {
  SplitMix64 r(seed * 0x9E3779B97F4A7C15ull ^ (mesh_key * 0xD1B54A32D192ED03ull) ^ (point + 1) * 0xABCDEF0123456789ull);
  r.next();
  return r.uniform();
}

std::uint64_t content_key(const std::string& h) {
  std::uint64_t k = 0;
  for (std::size_t i = 0; i < 16; ++i) {
    const int v = i < h.size() ? hex_digit(char(std::tolower(static_cast<unsigned char>(h[i])))) : -1;  // either case
    if (v < 0) fail(ErrorCode::invalid_argument, "content hash '" + h.substr(0, 64) + "' does not start with 16 hex digits");
    k = k << 4 | std::uint64_t(v);
  }
  return k;
}

// Full covariance plus a ridge of 1e-3 x the mean variance: descriptors span fewer than 512
// dimensions at some scales, and the plain covariance is then singular.
std::vector<double> mahalanobis(const std::vector<float>& x, std::size_t rows, std::size_t dim) {
  using MatF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  Eigen::Map<const MatF> X(x.data(), Eigen::Index(rows), Eigen::Index(dim));
  const Eigen::VectorXd mean = X.cast<double>().colwise().mean().transpose();
  MatF centred = X.rowwise() - mean.cast<float>().transpose();
  Eigen::MatrixXd cov = (centred.transpose() * centred).cast<double>() / double(std::max<std::size_t>(1, rows - 1));
  const double ridge = 1e-3 * cov.trace() / double(dim) + 1e-12;
  cov.diagonal().array() += ridge;
  Eigen::LLT<Eigen::MatrixXd> llt(cov);
  if (llt.info() != Eigen::Success) fail(ErrorCode::internal, "likelihood: covariance is not positive definite");
  // W = L^-1; whitened rows y = W (x - mean): Mahalanobis^2 = |y|^2.
  const Eigen::MatrixXd W = llt.matrixL().solve(Eigen::MatrixXd::Identity(Eigen::Index(dim), Eigen::Index(dim)));
  const MatF Wf = W.cast<float>();
  std::vector<double> out(rows);
  const std::size_t block = 4096;
  for (std::size_t b = 0; b < rows; b += block) {
    const Eigen::Index e = Eigen::Index(std::min(block, rows - b));
    const MatF Y = centred.middleRows(Eigen::Index(b), e) * Wf.transpose();
    for (Eigen::Index i = 0; i < e; ++i) out[b + std::size_t(i)] = double(Y.row(i).squaredNorm());
  }
  return out;
}

void sqrt_all(std::vector<float>& v) {
  for (float& x : v) x = std::sqrt(std::max(0.0f, x));
}

MatcherOptions retrieval_matcher_options(const RetrievalSettings& set, std::size_t s1, std::size_t S, std::size_t K) {
  MatcherOptions m;
  if (K == 1) {
    m.scales = {s1};
    m.candidates = 1;
  } else {
    for (std::size_t s = 0; s < S; ++s) m.scales.push_back(s);
    m.candidates = std::max<std::size_t>(1, set.research.candidates);
  }
  m.search = set.search;
  m.neighbors = set.research.neighbors;
  m.checks = set.research.checks;
  m.index = set.research.index;
  m.cost = set.research.cost;
  m.fallback = set.research.fallback;
  return m;
}

RegionMatcher build_matcher(TargetPoints T, const MatcherOptions& m) {
  Result<RegionMatcher> r = RegionMatcher::build(std::move(T), m);
  if (!r.ok()) fail(r.status().code(), r.status().message());
  return std::move(*r);
}

void Retriever::need_strict(const std::vector<std::size_t>& scales) {
  strict_.resize(c_.S);
  for (std::size_t s : scales)
    if (strict_[s].offset.empty()) strict_[s] = build_strict(c_.prof.at(s), c_.n, c_.P, c_.labels, c_.class_size, set_.threads);
}

void Retriever::need_likelihood(const std::vector<std::size_t>& scales, const std::vector<std::vector<float>>* raw) {
  mahal_.resize(c_.S);
  for (std::size_t s : scales)
    if (mahal_[s].empty()) mahal_[s] = mahalanobis(raw && !raw->empty() ? raw->at(s) : c_.desc.at(s), c_.n * c_.P, c_.dim);
}

void Retriever::need_norms() {
  if (!norm_.empty() || c_.desc.empty()) return;
  norm_.resize(c_.S);
  for (std::size_t s = 0; s < c_.S; ++s) {
    norm_[s].resize(c_.n * c_.P);
    for (std::size_t r = 0; r < c_.n * c_.P; ++r) norm_[s][r] = squared_norm(c_.desc[s].data() + r * c_.dim, c_.dim);
  }
}

void Retriever::need_calibration(const std::vector<std::size_t>& scales) {
  calib_.resize(c_.S);
  const std::size_t n = c_.n, R = c_.n * c_.P;
  for (std::size_t s : scales) {
    Calibration& cal = calib_[s];
    if (!cal.w1.empty()) continue;
    const std::vector<float>& prof = c_.prof.at(s);
    if (prof.size() != R * n) fail(ErrorCode::internal, "calibration without the profiles of scale " + std::to_string(s));
    std::vector<float> o1(R, kInfF), o2(R, kInfF);
    std::vector<std::uint32_t> a1(R, UINT32_MAX);
    parallel_for(R, set_.threads, 256, [&](std::size_t b, std::size_t e, unsigned) {
      for (std::size_t r = b; r < e; ++r) {
        const int own = c_.labels[r / c_.P];
        const float* row = prof.data() + r * n;
        for (std::size_t l = 0; l < n; ++l)
          if (c_.labels[l] >= 0 && c_.labels[l] != own) offer_nearest(row[l], std::uint32_t(l), o1[r], o2[r], a1[r]);
      }
    });
    set_nearest_other(s, o1, o2, std::move(a1));
  }
}

void Retriever::set_nearest_other(std::size_t s, const std::vector<float>& o1, const std::vector<float>& o2, std::vector<std::uint32_t> a1) {
  const std::size_t R = c_.n * c_.P;
  if (o1.size() != R || o2.size() != R || a1.size() != R) fail(ErrorCode::internal, "calibration: one distance per region");
  if (calib_.size() < c_.S) calib_.resize(c_.S);
  Calibration& cal = calib_.at(s);
  cal.a1 = std::move(a1);
  std::vector<float> tmp;
  const double median = median_except(o1.data(), R, SIZE_MAX, tmp);
  // A region with no other-class mesh keeps its distances (x 1); one at distance ~0 from
  // another class (a duplicate) is weighted by at most 1000.
  auto weight = [&](float o) { return std::isfinite(o) ? float(median / std::max(double(o), 1e-3 * median)) : 1.0f; };
  cal.w1.resize(R);
  cal.w2.resize(R);
  for (std::size_t r = 0; r < R; ++r) {
    cal.w1[r] = weight(o1[r]);
    cal.w2[r] = weight(o2[r]);
  }
}

void Retriever::need_places() {
  if (!places_.empty()) return;
  const std::size_t n = c_.n, P = c_.P, R = n * P;
  if (n > 65536) fail(ErrorCode::invalid_argument, "reverse evidence ranks at most 65,536 meshes");
  places_.resize(c_.S);
  for (std::size_t s = 0; s < c_.S; ++s) {
    const std::vector<float>& prof = c_.prof.at(s);
    if (prof.size() != R * n) fail(ErrorCode::internal, "reverse evidence without the profiles of scale " + std::to_string(s));
    std::vector<std::uint16_t>& out = places_[s];
    out.assign(n * R, 0);
    parallel_for(R, set_.threads, 256, [&](std::size_t b, std::size_t e, unsigned) {
      std::vector<std::uint64_t> keys;
      for (std::size_t r = b; r < e; ++r) {
        const std::size_t t = r / P;
        const float* row = prof.data() + r * n;
        keys.clear();
        for (std::size_t l = 0; l < n; ++l)
          if (l != t) keys.push_back(rank_key(row[l], l));  // by distance, ties by index
        std::sort(keys.begin(), keys.end());
        for (std::size_t k = 0; k < keys.size(); ++k) out[(keys[k] & 0xFFFFFFFFu) * R + r] = std::uint16_t(k);
      }
    });
  }
}

const Retriever::Calibration& Retriever::computed_calibration(std::size_t s) const {
  if (s >= calib_.size() || calib_[s].w1.empty())
    fail(ErrorCode::internal, "calibration of scale " + std::to_string(s) + " not computed");
  return calib_[s];
}

float Retriever::calibration(std::size_t s, std::size_t r, std::size_t q) const {
  if (!set_.research.calibrate) return 1.0f;
  const Calibration& cal = computed_calibration(s);
  return q != SIZE_MAX && cal.a1[r] == q ? cal.w2[r] : cal.w1[r];
}

std::vector<std::uint32_t> Retriever::select(std::size_t t, Selection method, std::size_t K, Protocol protocol, std::size_t q,
                                             SelectionScratch& w, std::vector<double>* values) const {
  const std::size_t P = c_.P;
  w.scores.assign(P, 0.0);
  const std::size_t s1 = c_.scale_of(set_.research.k1_scale);
  for (std::size_t p = 0; p < P; ++p) {
    double v = 0;
    if (method == Selection::random) {
      v = random_score(set_.seed, c_.keys.at(t), p);
    } else if (method == Selection::saliency) {
      if (saliency_.size() != c_.n * P) fail(ErrorCode::internal, "saliency selection without saliency values");
      v = saliency_[t * P + p];
    } else {
      double sum = 0, best = -std::numeric_limits<double>::infinity();
      std::size_t used = 0;
      for (std::size_t s = 0; s < c_.S; ++s) {
        if (K == 1 && s != s1) continue;
        const std::size_t r = t * P + p;
        double x;
        if (method == Selection::likelihood) x = mahal_.at(s).at(r);
        else if (protocol == Protocol::strict && q != SIZE_MAX) x = strict_at(s, r, q, w);
        else x = c_.score.at(s).at(r);
        if (!std::isnan(x)) {
          sum += x;
          best = std::max(best, x);
          ++used;
        }
      }
      v = used ? (set_.research.max_over_scales ? best : sum / double(used)) : kNaN;
    }
    // No score (a class without another member): random order, below every scored region.
    w.scores[p] = std::isnan(v) ? -1.0 - random_score(set_.seed, c_.keys.at(t), p) : v;
  }
  std::vector<std::uint32_t> sel = select_regions(w.scores, std::span<const Vec3>(c_.centres.data() + t * P, P),
                                                  set_.spacing * c_.radius[t], set_.max_regions);
  if (values) {
    values->clear();
    for (std::uint32_t p : sel) values->push_back(w.scores[p] < 0 ? kNaN : w.scores[p]);
  }
  return sel;
}

QueryPoints Retriever::corpus_query(std::size_t q, std::vector<MatchPoint>& points) const {
  QueryPoints Q;
  for (std::size_t s = 0; s < c_.S; ++s) Q.desc.push_back(c_.desc.empty() ? nullptr : c_.desc[s].data() + q * c_.P * c_.dim);
  points.resize(c_.P);
  for (std::size_t p = 0; p < c_.P; ++p) points[p] = point(c_.centres[q * c_.P + p], c_.normals[q * c_.P + p], c_.radius[q]);
  Q.points = points;
  return Q;
}

MatchPoint Retriever::point(const Vec3& x, const Vec3& n, double radius) {
  MatchPoint m;
  for (int k = 0; k < 3; ++k) {
    m.position[k] = float(x[k] / radius);
    m.normal[k] = n[k];
  }
  return m;
}

void Retriever::k1_from_profiles(std::size_t q, Selection method, Protocol protocol, std::vector<float>& d,
                                 SelectionScratch& w) const {
  const std::size_t s1 = c_.scale_of(set_.research.k1_scale);
  d.assign(c_.n, kInfF);
  for (std::size_t t = 0; t < c_.n; ++t) {
    if (t == q) continue;
    float best = kInfF;
    for (std::uint32_t p : select(t, method, 1, protocol, q, w)) {
      const std::size_t r = t * c_.P + p;
      best = std::min(best, c_.prof[s1][r * c_.n + q] * calibration(s1, r, q));
    }
    d[t] = best;
  }
}

double Retriever::strict_at(std::size_t s, std::size_t r, std::size_t q, SelectionScratch& w) const {
  const std::size_t N = c_.n * c_.P;
  constexpr double kNotYet = -1;  // scores are in [0, 1] or NaN
  if (w.strict_q != q || w.strict_of != this || w.strict.size() != c_.S * N) {
    w.strict.assign(c_.S * N, kNotYet);
    w.strict_q = q;
    w.strict_of = this;
  }
  double& x = w.strict[s * N + r];
  if (x == kNotYet) {
    dcg_tables(c_.n, w.gain, w.ideal);
    x = strict_dcg(strict_.at(s), c_.prof[s], c_.n, c_.P, c_.labels, r, q, w.gain, w.ideal);
  }
  return x;
}

void Retriever::reverse_evidence(std::size_t q, Selection method, Protocol protocol, std::vector<float>& e,
                                 SelectionScratch& w) const {
  if (method != Selection::distinction && method != Selection::random)
    fail(ErrorCode::invalid_argument, std::string("reverse evidence weighs regions by distinction or random scores, not ") +
                                          selection_name(method));
  const std::size_t n = c_.n, P = c_.P;
  dcg_tables(n, w.gain, w.ideal);  // the gain of each place
  const std::vector<double>& gain = w.gain;
  if (places_.size() != c_.S) fail(ErrorCode::internal, "reverse evidence before need_places()");
  e.assign(n, 0.0f);
  for (std::size_t t = 0; t < n; ++t) {
    if (t == q) continue;
    double num = 0, den = 0;
    for (std::size_t s = 0; s < c_.S; ++s) {
      const std::uint16_t* places = places_[s].data() + q * n * P;  // q's place in each region's list
      for (std::size_t p = 0; p < P; ++p) {
        const std::size_t r = t * P + p;
        double x;
        if (method == Selection::random) x = random_score(set_.seed, c_.keys.at(t), p);
        else if (protocol == Protocol::strict) x = strict_at(s, r, q, w);
        else x = c_.score.at(s).at(r);
        if (!(x > 0)) continue;  // unrankable (NaN) or of no weight
        const double wt = std::pow(std::min(x, 1.0), set_.research.reverse_gamma);
        num += wt * gain[places[r]];
        den += wt;
      }
    }
    e[t] = den > 0 ? float(num / den) : 0.0f;
  }
}

void Retriever::targets(const std::vector<std::vector<std::uint32_t>>& selected, std::size_t K, TargetPoints& T) const {
  const std::size_t n = c_.n, dim = c_.dim;
  T.dim = dim;
  T.start.assign(n + 1, 0);
  for (std::size_t t = 0; t < n; ++t) T.start[t + 1] = T.start[t] + selected[t].size();
  const std::size_t M = T.start[n];
  T.desc.resize(c_.S);
  T.norm.resize(c_.S);
  const MatcherOptions mo = matcher_options(K);
  for (std::size_t s = 0; s < c_.S; ++s) {
    if (std::find(mo.scales.begin(), mo.scales.end(), s) == mo.scales.end()) {
      T.desc[s].clear();
      T.norm[s].clear();
      continue;
    }
    T.desc[s].resize(M * dim);
    T.norm[s].resize(norm_.empty() ? 0 : M);
    for (std::size_t t = 0; t < n; ++t)
      for (std::size_t j = 0; j < selected[t].size(); ++j) {
        const std::size_t r = t * c_.P + selected[t][j];
        std::memcpy(T.desc[s].data() + (T.start[t] + j) * dim, c_.desc[s].data() + r * dim, dim * sizeof(float));
        if (!norm_.empty()) T.norm[s][T.start[t] + j] = norm_[s][r];
      }
  }
  T.scale_weight.clear();
  T.alt_weight.clear();
  T.alt_mesh.clear();
  if (set_.research.calibrate) calibrate_targets(selected, mo.scales, T);
  T.points.resize(M);
  for (std::size_t t = 0; t < n; ++t)
    for (std::size_t j = 0; j < selected[t].size(); ++j) {
      const std::size_t r = t * c_.P + selected[t][j];
      T.points[T.start[t] + j] = point(c_.centres[r], c_.normals[r], c_.radius[t]);
    }
}

void Retriever::calibrate_targets(const std::vector<std::vector<std::uint32_t>>& selected, const std::vector<std::size_t>& scales,
                                  TargetPoints& T) const {
  const std::size_t n = c_.n;
  std::vector<std::size_t> start(n + 1, 0);
  for (std::size_t t = 0; t < n; ++t) start[t + 1] = start[t] + selected[t].size();
  const std::size_t top = scales.empty() ? 0 : *std::max_element(scales.begin(), scales.end()) + 1;
  const std::size_t S = std::max(top, T.desc.size());
  T.scale_weight.assign(S, {});
  T.alt_weight.assign(S, {});
  T.alt_mesh.assign(S, {});
  for (std::size_t s : scales) {
    const Calibration& cal = computed_calibration(s);
    T.scale_weight[s].resize(start[n]);
    T.alt_weight[s].resize(start[n]);
    T.alt_mesh[s].resize(start[n]);
    for (std::size_t t = 0; t < n; ++t)
      for (std::size_t j = 0; j < selected[t].size(); ++j) {
        const std::size_t r = t * c_.P + selected[t][j], at = start[t] + j;
        T.scale_weight[s][at] = cal.w1[r];
        T.alt_weight[s][at] = cal.w2[r];
        T.alt_mesh[s][at] = cal.a1[r];
      }
  }
}


}  // namespace distinct::detail
