// Shape retrieval focused on distinctive regions and its leave-one-out evaluation (paper
// Sec. 5, Table I, Figs. 11-12, Table II; statistics ../shared/reference/psb-metrics.md;
// matching ../shared/reference/matching.md). Everything is read from the store once (the
// corpus: classified meshes with fresh descriptors, their regions, descriptors, exact
// distance profiles and stored distinction), then each query is answered in memory:
//
//  * each target is represented by the regions select_regions() picks by the method's score;
//  * K = 1: distance = min over the query's descriptors of one scale and the target's
//    selected ones. That minimum over the query's descriptors is exactly the stored profile
//    entry (target region, query mesh), so K = 1 needs no descriptor arithmetic at all;
//  * K >= 2: correspondence costs by matrix products of the query's descriptors with the
//    selected ones (all scales), then best_match() per target;
//  * strict protocol: a target region's distinction as if the query were not in the
//    database, from the stored profile in O(class size) (retrieval/strict.h).
#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <cblas.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <numeric>
#include <optional>
#include <sstream>

#include "distinct/evaluation.h"
#include "distinct/store.h"
#include "store/database_impl.h"
#include "store/tables.h"
#include "util/blas.h"
#include "util/failure.h"
#include "util/parallel.h"
#include "util/random.h"
#include "retrieval/strict.h"

namespace distinct {

const char* selection_name(Selection s) {
  switch (s) {
    case Selection::distinction: return "distinction";
    case Selection::random: return "random";
    case Selection::likelihood: return "likelihood";
    case Selection::saliency: return "saliency";
    case Selection::centroid: return "centroid";
    case Selection::oracle: return "oracle";
    case Selection::predicted: return "predicted";
  }
  return "distinction";
}

bool parse_selection(const std::string& name, Selection& out) {
  for (Selection s : {Selection::distinction, Selection::random, Selection::likelihood, Selection::saliency,
                      Selection::centroid, Selection::oracle, Selection::predicted})
    if (name == selection_name(s)) {
      out = s;
      return true;
    }
  return false;
}

const char* protocol_name(Protocol p) { return p == Protocol::strict ? "strict" : "paper"; }

namespace {

using detail::fail;
using detail::Statement;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr float kInfF = std::numeric_limits<float>::infinity();
using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

using detail::rank_key;

// Uniform in [0, 1) per (seed, mesh id, point): the random selection's score.
double random_score(std::uint64_t seed, std::int64_t mesh, std::size_t point) {
  detail::SplitMix64 r(seed * 0x9E3779B97F4A7C15ull ^ (std::uint64_t(mesh) * 0xD1B54A32D192ED03ull) ^ (point + 1) * 0xABCDEF0123456789ull);
  r.next();
  return r.uniform();
}

// The HSD options of a parameter set, from its canonical parameters (kind "hsd").
HsdOptions hsd_options(const std::string& kind, const std::string& json) {
  if (kind != "hsd") fail(ErrorCode::not_supported, "descriptor kind '" + kind + "' has no centroid or query support");
  auto number = [&](const char* key) -> double {
    const std::string k = std::string("\"") + key + "\":";
    const std::size_t at = json.find(k);
    if (at == std::string::npos) fail(ErrorCode::corruption, "parameter set lacks '" + std::string(key) + "'");
    const std::string rest = json.substr(at + k.size());
    if (rest.rfind("true", 0) == 0) return 1;
    if (rest.rfind("false", 0) == 0) return 0;
    return std::strtod(rest.c_str(), nullptr);
  };
  HsdOptions o;
  o.shells = int(number("shells"));
  o.frequencies = int(number("frequencies"));
  o.angular_bandwidth = int(number("angular_bandwidth"));
  o.truncation = int(number("truncation"));
  o.normalize = number("normalize") != 0;
  const double sigma = number("sigma");
  // The canonical text rounds sigma; keep the exact default when it is that value.
  if (std::abs(sigma - o.sigma) > 1e-4) o.sigma = sigma;
  if (HarmonicShapeDescriptor(o).info().parameters != json)
    fail(ErrorCode::not_supported, "cannot rebuild the descriptor of parameters " + json);
  return o;
}

// How the meshes of parameter set `ps` were sampled and described (its stored record).
struct SetRecipe {
  SamplingOptions sampling;
  HsdOptions hsd;
};
SetRecipe set_recipe(const detail::Connection& db, std::int64_t ps) {
  Statement s = db.prepare(detail::statement("parameter_set_record"));
  s.bind(1, ps);
  if (!s.step()) fail(ErrorCode::not_found, "no parameter set " + std::to_string(ps));
  SetRecipe r;
  r.sampling.count = std::uint32_t(s.integer(2));
  r.sampling.seed = std::uint64_t(s.integer(3));
  r.hsd = hsd_options(s.text(0), s.text(1));
  return r;
}

// What retrieval reads from the store: the classified meshes with fresh descriptors of one
// parameter set, in mesh id order.
struct Corpus {
  detail::ParameterSetInfo ps;
  std::string classification, db_path;
  HsdOptions hsd;
  SamplingOptions sampling;
  std::size_t n = 0, P = 0, S = 0, dim = 0;
  std::vector<std::int64_t> ids;
  std::vector<std::string> hashes, names, class_names;  // per mesh
  std::vector<int> labels;                      // dense class per mesh
  std::vector<std::size_t> class_size;          // per label
  std::vector<double> radius;
  std::vector<Vec3> centres, normals;           // n x P
  std::vector<std::int64_t> region_ids;         // n x P
  std::vector<std::vector<float>> desc;         // [scale] n x P x dim (when loaded)
  std::vector<std::vector<float>> prof;         // [scale] (n x P) x n (when loaded)
  std::vector<std::vector<double>> score;       // [scale] n x P stored distinction, NaN: unrankable
  std::int64_t run_id = 0;                      // the exact dcg run the scores are from
  std::string run_computed_at;
  std::size_t scale_of(double s) const { return detail::scale_index(ps, s); }
};

struct LoadWhat {
  bool profiles = false, descriptors = false, scores = true;
};

Corpus load_corpus(const detail::Connection& db, const std::string& db_path, std::int64_t ps_id,
                   const std::string& classification, const LoadWhat& what) {
  Corpus c;
  c.db_path = db_path;
  c.ps = detail::resolve_parameter_set(db, ps_id);
  const detail::ClassificationInfo cf = detail::resolve_classification(db, classification);
  c.classification = cf.name;
  c.P = c.ps.points;
  c.S = c.ps.scales.size();
  c.dim = c.ps.dimension;
  const SetRecipe recipe = set_recipe(db, c.ps.id);
  c.sampling = recipe.sampling;
  c.hsd = recipe.hsd;
  const detail::RankedMeshes ranked = detail::ranked_meshes(db, c.ps.id);
  std::vector<std::int64_t> class_id(ranked.size(), 0);
  std::vector<std::string> class_name(ranked.size());
  {
    Statement s = db.prepare(detail::statement("class_members_of"));
    s.bind(1, cf.id);
    while (s.step()) {
      const std::size_t l = ranked.find(s.integer(0));
      if (l == SIZE_MAX) continue;
      class_id[l] = s.integer(1);
      class_name[l] = s.text(2);
    }
  }
  std::map<std::int64_t, std::string> names;
  {
    Statement s = db.prepare(detail::statement("mesh_names"));
    while (s.step()) names[s.integer(0)] = s.text(1);
  }
  std::vector<std::size_t> pick;  // corpus -> ranked
  std::map<std::int64_t, int> dense;
  for (std::size_t l = 0; l < ranked.size(); ++l) {
    if (class_id[l] == 0) continue;
    pick.push_back(l);
    c.ids.push_back(ranked.meshes[l].id);
    c.hashes.push_back(ranked.meshes[l].hash);
    c.names.push_back(names[ranked.meshes[l].id]);
    c.class_names.push_back(class_name[l]);
    c.radius.push_back(ranked.meshes[l].radius_max);
    c.labels.push_back(dense.emplace(class_id[l], int(dense.size())).first->second);
  }
  c.n = pick.size();
  c.class_size.assign(dense.size(), 0);
  for (int l : c.labels) ++c.class_size[std::size_t(l)];
  const std::size_t m = ranked.size(), n = c.n, P = c.P;
  const detail::RegionTable regions = detail::read_regions(db, c.ps, ranked);
  c.centres.resize(n * P);
  c.normals.resize(n * P);
  c.region_ids.resize(n * P);
  for (std::size_t e = 0; e < n; ++e)
    for (std::size_t p = 0; p < P; ++p) {
      const std::size_t r = pick[e] * P + p;
      c.centres[e * P + p] = regions.centres[r];
      c.normals[e * P + p] = regions.normals[r];
      c.region_ids[e * P + p] = regions.ids[r];
    }
  if (what.scores) {
    const std::vector<detail::RunRow> runs = detail::runs_for(db, c.ps.id, cf.id, "dcg", "exact");
    const std::string fix = "run `distinct recompute " + db_path + " --classification " + cf.name + "` (exact, not --approx)";
    if (runs.empty()) fail(ErrorCode::not_found, "no exact distinction of classification '" + cf.name + "': " + fix);
    if (runs.front().state != "fresh")
      fail(ErrorCode::stale, "the distinction of classification '" + cf.name + "' is " + runs.front().state + ": " + fix);
    c.run_id = runs.front().id;
    c.run_computed_at = runs.front().computed_at;
    std::vector<std::size_t> row_of_ranked(m * P, SIZE_MAX);
    for (std::size_t e = 0; e < n; ++e)
      for (std::size_t p = 0; p < P; ++p) row_of_ranked[pick[e] * P + p] = e * P + p;
    c.score.assign(c.S, std::vector<double>(n * P, detail::kAbsent));
    Statement s = db.prepare(detail::statement("run_scores"));
    s.bind(1, runs.front().id);
    while (s.step()) {
      auto it = regions.row_of.find(s.integer(0));
      const std::size_t scale = std::size_t(s.integer(1));
      if (it == regions.row_of.end() || scale >= c.S || row_of_ranked[it->second] == SIZE_MAX) continue;
      c.score[scale][row_of_ranked[it->second]] = s.type(2) == SQLITE_NULL ? kNaN : s.real(2);
    }
    for (const auto& v : c.score)
      for (double x : v)
        if (x == detail::kAbsent) fail(ErrorCode::stale, "distinction scores are missing for some regions: " + fix);
  }
  // (After the run check: a database without distinction is told which command computes it.)
  if (c.n < 2)
    fail(ErrorCode::invalid_argument, "classification '" + cf.name + "' has " + std::to_string(c.n) +
                                          " classified meshes with descriptors: nothing to retrieve");
  if (what.descriptors) {
    std::vector<float> all;
    c.desc.resize(c.S);
    for (std::size_t s = 0; s < c.S; ++s) {
      detail::read_scale_descriptors(db, c.ps, s, ranked, all);
      c.desc[s].resize(n * P * c.dim);
      for (std::size_t e = 0; e < n; ++e)
        std::memcpy(c.desc[s].data() + e * P * c.dim, all.data() + pick[e] * P * c.dim, P * c.dim * sizeof(float));
    }
  }
  if (what.profiles) {
    std::vector<float> all;
    std::vector<char> fresh;
    c.prof.resize(c.S);
    for (std::size_t s = 0; s < c.S; ++s) {
      detail::read_profiles(db, c.ps, s, ranked, all, fresh);
      for (std::size_t a : pick)
        for (std::size_t b : pick)
          if (a != b && !fresh[a * m + b])
            fail(ErrorCode::stale, "distance profiles at scale " + std::to_string(c.ps.scales[s]) +
                                       " are missing or stale: run `distinct recompute " + db_path + " --classification " +
                                       cf.name + "` (exact, not --approx)");
      c.prof[s].resize(n * P * n);
      for (std::size_t e = 0; e < n; ++e)
        for (std::size_t p = 0; p < P; ++p) {
          const float* src = all.data() + (pick[e] * P + p) * m;
          float* dst = c.prof[s].data() + (e * P + p) * n;
          for (std::size_t f = 0; f < n; ++f) dst[f] = src[pick[f]];
        }
    }
  }
  return c;
}

// Least likely first: squared Mahalanobis distance of each row of one scale under a Gaussian
// fitted to all of them (full covariance plus a ridge of 1e-3 x the mean variance: descriptors span fewer
// than 512 dimensions at some scales, and the plain covariance is then singular).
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

// The matcher's options for K under `set` (s1: the k1 scale's index, S scales).
MatcherOptions retrieval_matcher_options(const RetrievalSettings& set, std::size_t s1, std::size_t S, std::size_t K) {
  MatcherOptions m;
  if (K == 1) {
    m.scales = {s1};
    m.candidates = 1;
  } else {
    for (std::size_t s = 0; s < S; ++s) m.scales.push_back(s);
    m.candidates = std::max<std::size_t>(1, set.candidates);
  }
  m.search = set.search;
  m.neighbors = set.neighbors;
  m.checks = set.checks;
  m.index = set.index;
  m.cost = set.cost;
  m.fallback = set.fallback;
  m.focus = set.focus;
  return m;
}

RegionMatcher build_matcher(TargetPoints T, const MatcherOptions& m) {
  Result<RegionMatcher> r = RegionMatcher::build(std::move(T), m);
  if (!r.ok()) fail(r.status().code(), r.status().message());
  return std::move(*r);
}

// Per-worker scratch of the selection.
struct Scratch {
  std::vector<double> scores;
  std::vector<std::uint32_t> buf;
};

// The engine of evaluation and queries over one loaded corpus.
class Retriever {
 public:
  Retriever(const Corpus& c, const RetrievalSettings& set) : c_(c), set_(set) {}

  void need_strict(const std::vector<std::size_t>& scales) {
    strict_.resize(c_.S);
    for (std::size_t s : scales)
      if (strict_[s].offset.empty()) strict_[s] = detail::build_strict(c_.prof[s], c_.n, c_.P, c_.labels, c_.class_size, set_.threads);
  }
  void need_likelihood(const std::vector<std::size_t>& scales, const std::vector<std::vector<float>>* raw = nullptr) {
    mahal_.resize(c_.S);
    for (std::size_t s : scales)
      if (mahal_[s].empty()) mahal_[s] = mahalanobis(raw && !raw->empty() ? raw->at(s) : c_.desc.at(s), c_.n * c_.P, c_.dim);
  }
  void set_saliency(std::vector<double> s) { saliency_ = std::move(s); }
  void set_seed(std::uint64_t seed) { set_.seed = seed; }
  // Squared norms of every corpus descriptor (for targets(), computed once).
  void need_norms() {
    if (!norm_.empty() || c_.desc.empty()) return;
    norm_.resize(c_.S);
    for (std::size_t s = 0; s < c_.S; ++s) {
      norm_[s].resize(c_.n * c_.P);
      for (std::size_t r = 0; r < c_.n * c_.P; ++r) {
        double a = 0;
        for (std::size_t k = 0; k < c_.dim; ++k) a += double(c_.desc[s][r * c_.dim + k]) * c_.desc[s][r * c_.dim + k];
        norm_[s][r] = float(a);
      }
    }
  }
  // The regions of target t selected by `method` (K decides the scales scored), with q the
  // query under the strict protocol (SIZE_MAX: none left out).
  // values (if given): the selected regions' scores (NaN: none).
  std::vector<std::uint32_t> select(std::size_t t, Selection method, std::size_t K, Protocol protocol, std::size_t q,
                                    Scratch& w, std::vector<double>* values = nullptr) const {
    const std::size_t P = c_.P;
    w.scores.assign(P, 0.0);
    const std::size_t s1 = c_.scale_of(set_.k1_scale);
    for (std::size_t p = 0; p < P; ++p) {
      double v = 0;
      if (method == Selection::random) {
        v = random_score(set_.seed, c_.ids[t], p);
      } else if (method == Selection::saliency) {
        v = saliency_[t * P + p];
      } else {
        double sum = 0, best = -std::numeric_limits<double>::infinity();
        std::size_t used = 0;
        for (std::size_t s = 0; s < c_.S; ++s) {
          if (K == 1 && s != s1) continue;
          const std::size_t r = t * P + p;
          double x;
          if (method == Selection::likelihood) x = mahal_[s][r];
          else if (protocol == Protocol::strict && q != SIZE_MAX) x = detail::strict_score(strict_[s], c_.prof[s], c_.n, c_.P, c_.labels, r, q, w.buf);
          else x = c_.score[s][r];
          if (!std::isnan(x)) {
            sum += x;
            best = std::max(best, x);
            ++used;
          }
        }
        v = used ? (set_.max_over_scales ? best : sum / double(used)) : kNaN;
      }
      // No score (a class without another member): random order, below every scored region.
      w.scores[p] = std::isnan(v) ? -1.0 - random_score(set_.seed, c_.ids[t], p) : v;
    }
    std::vector<std::uint32_t> sel = select_regions(w.scores, std::span<const Vec3>(c_.centres.data() + t * P, P),
                                                    set_.spacing * c_.radius[t], set_.max_regions);
    if (values) {
      values->clear();
      for (std::uint32_t p : sel) values->push_back(w.scores[p] < 0 ? kNaN : w.scores[p]);
    }
    return sel;
  }

  // Corpus mesh q as a query: its descriptors at every scale and its points.
  QueryPoints corpus_query(std::size_t q, std::vector<MatchPoint>& points) const {
    QueryPoints Q;
    for (std::size_t s = 0; s < c_.S; ++s) Q.desc.push_back(c_.desc.empty() ? nullptr : c_.desc[s].data() + q * c_.P * c_.dim);
    points.resize(c_.P);
    for (std::size_t p = 0; p < c_.P; ++p) points[p] = point(c_.centres[q * c_.P + p], c_.normals[q * c_.P + p], c_.radius[q]);
    Q.points = points;
    return Q;
  }

  static MatchPoint point(const Vec3& x, const Vec3& n, double radius) {
    MatchPoint m;
    for (int k = 0; k < 3; ++k) {
      m.position[k] = float(x[k] / radius);
      m.normal[k] = n[k];
    }
    return m;
  }

  // K = 1 distances from corpus mesh q by the stored profiles: d[t] = min over the selected
  // regions r of t of profile(r, q).
  void k1_from_profiles(std::size_t q, Selection method, Protocol protocol, std::vector<float>& d, Scratch& w) const {
    const std::size_t s1 = c_.scale_of(set_.k1_scale);
    d.assign(c_.n, kInfF);
    for (std::size_t t = 0; t < c_.n; ++t) {
      if (t == q) continue;
      float best = kInfF;
      for (std::uint32_t p : select(t, method, 1, protocol, q, w)) best = std::min(best, c_.prof[s1][(t * c_.P + p) * c_.n + q]);
      d[t] = best;
    }
  }

  // How targets are matched for K: K = 1 compares the k1 scale's descriptors and keeps each
  // target point's single nearest query point; K >= 2 sums over every scale.
  MatcherOptions matcher_options(std::size_t K) const { return retrieval_matcher_options(set_, c_.scale_of(set_.k1_scale), c_.S, K); }

  // The selected regions of every target as the matcher's target points (from the loaded
  // corpus), written into T's buffers (reused: 48 MB per query on the PSB subset, which fresh
  // allocations would page-fault in and zero every time).
  // values[t] (if given): the selected regions' distinction, for the target weight.
  void targets(const std::vector<std::vector<std::uint32_t>>& selected, std::size_t K, TargetPoints& T,
               const std::vector<std::vector<double>>* values = nullptr) const {
    const std::size_t n = c_.n, dim = c_.dim;
    T.dim = dim;
    T.label = c_.labels;
    T.weight.clear();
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
    T.points.resize(M);
    for (std::size_t t = 0; t < n; ++t)
      for (std::size_t j = 0; j < selected[t].size(); ++j) {
        const std::size_t r = t * c_.P + selected[t][j];
        T.points[T.start[t] + j] = point(c_.centres[r], c_.normals[r], c_.radius[t]);
      }
    if (values && set_.target_weight > 0) T.weight = target_weights(*values, set_.target_weight);
  }

  // 1 - w x distinction per selected region (1 where it has none).
  static std::vector<float> target_weights(const std::vector<std::vector<double>>& values, double w) {
    std::vector<float> out;
    for (const auto& v : values)
      for (double x : v) out.push_back(std::isnan(x) ? 1.0f : float(std::max(0.0, 1.0 - w * x)));
    return out;
  }

 private:
  const Corpus& c_;
  RetrievalSettings set_;
  std::vector<detail::StrictScale> strict_;
  std::vector<std::vector<double>> mahal_;
  std::vector<std::vector<float>> norm_;  // [scale] n x P (need_norms)
  std::vector<double> saliency_;  // n x P, at the region centres
};

// Mesh saliency per vertex of each mesh (ids, content hashes, names, geometry): the stored
// values where they are of the current content, else computed (in parallel) and, when the
// database is writable, stored in vertex_saliency.
std::vector<std::vector<float>> vertex_saliencies(detail::Connection& db, bool writable, const std::vector<std::int64_t>& ids,
                                                  const std::vector<std::string>& hashes, const std::vector<std::string>& names,
                                                  const std::vector<Mesh>& meshes, unsigned threads) {
  const std::size_t n = ids.size();
  std::vector<std::vector<float>> vs(n);
  std::vector<char> fresh(n, 0);
  {
    Statement s = db.prepare(detail::statement("saliency_of"));
    for (std::size_t i = 0; i < n; ++i) {
      s.reset();
      s.bind(1, ids[i]);
      if (!s.step() || s.text(0) != hashes[i]) continue;
      const auto blob = s.blob(1);
      if (blob.size() % sizeof(float) != 0) fail(ErrorCode::corruption, names[i] + ": saliency of a bad size");
      vs[i].resize(blob.size() / sizeof(float));
      if (!blob.empty()) std::memcpy(vs[i].data(), blob.data(), blob.size());
      fresh[i] = 1;
    }
  }
  std::vector<std::string> errors(n);
  detail::parallel_for(n, threads, 1, [&](std::size_t b, std::size_t e, unsigned) {
    for (std::size_t i = b; i < e; ++i) {
      if (fresh[i] && vs[i].size() == meshes[i].vertices.size()) continue;
      fresh[i] = 0;
      Result<std::vector<float>> v = mesh_saliency(meshes[i]);
      if (!v.ok()) errors[i] = names[i] + ": " + v.status().message();
      else vs[i] = std::move(*v);
    }
  });
  for (const std::string& e : errors)
    if (!e.empty()) fail(ErrorCode::invalid_argument, e);
  if (writable) {
    detail::Transaction tx(db);
    Statement del = db.prepare(detail::statement("delete_saliency")), put = db.prepare(detail::statement("put_saliency"));
    for (std::size_t i = 0; i < n; ++i) {
      if (fresh[i]) continue;
      del.reset();
      del.bind(1, ids[i]).run();
      put.reset();
      put.bind(1, ids[i]).bind(2, hashes[i]).bind_blob(3, vs[i].data(), vs[i].size() * sizeof(float)).run();
    }
    tx.commit();
  }
  return vs;
}

// Saliency at every region centre of the corpus (n x P), from vertex_saliencies().
std::vector<double> region_saliency(detail::Connection& db, bool writable, const Corpus& c, unsigned threads) {
  std::vector<Mesh> meshes(c.n);
  for (std::size_t i = 0; i < c.n; ++i) meshes[i] = detail::read_geometry(db, c.ids[i], true);
  const std::vector<std::vector<float>> vs = vertex_saliencies(db, writable, c.ids, c.hashes, c.names, meshes, threads);
  std::vector<double> out(c.n * c.P);
  for (std::size_t i = 0; i < c.n; ++i) {
    const std::vector<double> at = saliency_at(meshes[i], vs[i], std::span<const Vec3>(c.centres.data() + i * c.P, c.P));
    std::copy(at.begin(), at.end(), out.begin() + std::ptrdiff_t(i * c.P));
  }
  return out;
}

// Ranks every other mesh by d (ties by index) and scores the list for query q.
void score_query(const Corpus& c, std::size_t q, const std::vector<float>& d, RetrievalScores& out,
                 std::array<double, kRecallLevels>& pr) {
  const std::vector<std::uint32_t> ranks = relevant_ranks(d, q, c.labels);
  const std::size_t C = c.class_size[std::size_t(c.labels[q])] - 1;
  out = score_relevant_ranks(ranks, c.n - 1, C);
  pr = interpolated_precision(ranks, C);
}

// The median of row[t] over the finite entries t != skip; 1 when there are none or it is not
// positive (a divisor that leaves the row as it is).
double median_except(const float* row, std::size_t n, std::size_t skip, std::vector<float>& tmp) {
  tmp.clear();
  for (std::size_t t = 0; t < n; ++t)
    if (t != skip && std::isfinite(row[t])) tmp.push_back(row[t]);
  if (tmp.empty()) return 1.0;
  std::nth_element(tmp.begin(), tmp.begin() + std::ptrdiff_t(tmp.size() / 2), tmp.end());
  const double m = tmp[tmp.size() / 2];
  return m > 0 ? m : 1.0;
}

// The "predicted" row (paper Sec. 5's future work, the query side): the query's own
// descriptors ranked by predicted distinction, from its profile rows (rows[s]: P x n, the
// distance of each of its scale-s descriptors to the closest descriptor of each mesh): how each
// ranks the meshes' classes, the query's own class unknown and mesh `self` (the query, if
// stored) left out. The best `predicted_regions` of them are each matched against every
// descriptor of their scale (their profile rows), divided by the row's median and summed.
void predicted_from_rows(const std::vector<const float*>& rows, std::size_t P, std::span<const int> labels, std::size_t self,
                         const RetrievalSettings& set, std::vector<float>& d, std::vector<float>& tmp) {
  const std::size_t n = labels.size();
  const QueryPrediction kind = set.predicted_kind == QueryPrediction::none ? QueryPrediction::dcg_z : set.predicted_kind;
  std::vector<std::uint8_t> skip(n, 0);
  if (self < n) skip[self] = 1;
  std::vector<std::pair<double, std::size_t>> ranked;  // (-prediction, scale x P + point)
  for (std::size_t s = 0; s < rows.size(); ++s) {
    Result<std::vector<double>> pr = predict_query_points(std::span<const float>(rows[s], P * n), P, labels, kind, skip);
    if (!pr.ok()) fail(pr.status().code(), pr.status().message());
    for (std::size_t p = 0; p < P; ++p)
      if (!std::isnan((*pr)[p])) ranked.emplace_back(-(*pr)[p], s * P + p);
  }
  std::sort(ranked.begin(), ranked.end());
  d.assign(n, 0.0f);
  const std::size_t take = std::min(ranked.size(), std::max<std::size_t>(1, set.predicted_regions));
  if (take == 0) d.assign(n, kInfF);
  for (std::size_t k = 0; k < take; ++k) {
    const float* row = rows[ranked[k].second / P] + (ranked[k].second % P) * n;
    const float med = float(median_except(row, n, self, tmp));
    for (std::size_t t = 0; t < n; ++t) d[t] += row[t] / med;
  }
}

// The same for corpus mesh q, from the stored profiles.
void predicted_distances(const Corpus& c, std::size_t q, const RetrievalSettings& set, std::vector<float>& d,
                         std::vector<float>& tmp) {
  std::vector<const float*> rows;
  for (std::size_t s = 0; s < c.S; ++s) rows.push_back(c.prof[s].data() + q * c.P * c.n);
  predicted_from_rows(rows, c.P, c.labels, q, set, d, tmp);
}

// Fusion: d[t] <- d[t] / median d + sum over the parts of w x part[t] / median part, medians
// over the query's finite entries (t != q); an infinite d stays infinite.
struct FusionPart {
  const float* row;
  double weight;
};
void fuse(std::vector<float>& d, std::size_t q, const std::vector<FusionPart>& parts, std::vector<float>& tmp) {
  const double md = median_except(d.data(), d.size(), q, tmp);
  std::vector<double> scale;
  for (const FusionPart& p : parts) scale.push_back(p.weight / median_except(p.row, d.size(), q, tmp));
  for (std::size_t t = 0; t < d.size(); ++t) {
    if (!std::isfinite(d[t])) continue;
    double v = d[t] / md;
    for (std::size_t k = 0; k < parts.size(); ++k) v += scale[k] * parts[k].row[t];
    d[t] = float(v);
  }
}

// The mean of rows of the same (method, K, protocol) under several seeds: per query and
// overall, with the standard deviation of the overall means.
EvaluationRow average_rows(std::vector<EvaluationRow>& each) {
  EvaluationRow row = each.front();
  const double k = double(each.size());
  auto fields = {&RetrievalScores::nearest_neighbor, &RetrievalScores::first_tier, &RetrievalScores::second_tier,
                 &RetrievalScores::e_measure, &RetrievalScores::dcg};
  for (std::size_t qi = 0; qi < row.per_query.size(); ++qi)
    for (auto f : fields) {
      double sum = 0;
      for (const EvaluationRow& r : each) sum += r.per_query[qi].*f;
      row.per_query[qi].*f = sum / k;
    }
  row.mean = mean_scores(row.per_query);
  for (auto f : fields) {
    double ss = 0;
    for (const EvaluationRow& r : each) ss += (r.mean.*f - row.mean.*f) * (r.mean.*f - row.mean.*f);
    row.seed_sd.*f = each.size() > 1 ? std::sqrt(ss / (k - 1)) : 0.0;
  }
  for (std::size_t l = 0; l < kRecallLevels; ++l) {
    double sum = 0;
    for (const EvaluationRow& r : each) sum += r.precision[l];
    row.precision[l] = sum / k;
  }
  row.unmatched = row.fallback = 0;
  for (const EvaluationRow& r : each) {  // per seed, on average
    row.unmatched += r.unmatched;
    row.fallback += r.fallback;
  }
  row.unmatched /= each.size();
  row.fallback /= each.size();
  row.seeds = each.size();  // (keep_distances: the first seed's, copied with the row)
  return row;
}

// Centroid descriptors of every corpus mesh from its stored geometry, as n x n distances.
std::vector<float> centroid_distances(const detail::Connection& db, const Corpus& c, unsigned threads) {
  std::vector<Mesh> meshes(c.n);
  for (std::size_t i = 0; i < c.n; ++i) meshes[i] = detail::read_geometry(db, c.ids[i], true);
  Result<std::vector<float>> d = centroid_distance_matrix(
      c.n, [&](std::size_t i) -> Result<Mesh> { return meshes[i]; }, HarmonicShapeDescriptor(c.hsd), threads);
  if (!d.ok()) fail(d.status().code(), "centroid descriptor: " + d.status().message());
  return std::move(*d);
}

}  // namespace

Result<EvaluationReport> Database::evaluate(const EvaluationOptions& o) {
  return detail::guarded([&]() -> Result<EvaluationReport> {
    const auto t0 = Clock::now();
    bool want_k2 = false;
    for (std::size_t k : o.ks) {
      if (k == 0) return Status(ErrorCode::invalid_argument, "K must be at least 1");
      if (k > 1) want_k2 = true;
      if (k > o.settings.max_regions && o.settings.max_regions != 0)
        return Status(ErrorCode::invalid_argument, "K = " + std::to_string(k) + " is larger than the " +
                                                       std::to_string(o.settings.max_regions) + " regions selected per mesh");
    }
    bool strict_distinction = false;
    for (Selection m : o.methods)
      for (Protocol p : o.protocols) strict_distinction |= m == Selection::distinction && p == Protocol::strict;
    if (o.settings.search == CandidateSearch::flann && (want_k2 || o.settings.sqrt_descriptors) && strict_distinction)
      return Status(ErrorCode::invalid_argument,
                    "--search flann needs one index per query under the strict protocol's distinction (its selection "
                    "leaves each query out): evaluate it with --protocol paper, or use --search exhaustive");
    if (o.methods.empty() || o.ks.empty() || o.protocols.empty())
      return Status(ErrorCode::invalid_argument, "nothing to evaluate: give methods, K and protocols");
    bool want_likelihood = false;
    for (Selection m : o.methods) want_likelihood |= m == Selection::likelihood;
    LoadWhat what;
    what.profiles = true;
    what.descriptors = want_k2 || want_likelihood || o.settings.sqrt_descriptors || o.settings.focus.active();
    Corpus loaded = load_corpus(*impl_->db, impl_->path, o.parameter_set, o.classification, what);
    std::vector<std::vector<float>> raw;  // likelihood is of the descriptors as computed
    if (o.settings.sqrt_descriptors) {
      if (want_likelihood) raw = loaded.desc;
      for (auto& d : loaded.desc) sqrt_all(d);
    }
    const Corpus& c = loaded;
    const std::size_t s1 = c.scale_of(o.settings.k1_scale);
    detail::SingleThreadedBlas blas_guard;
    Retriever R(c, o.settings);
    std::vector<std::size_t> all_scales(c.S), k1_scales{s1};
    std::iota(all_scales.begin(), all_scales.end(), 0);
    auto progress = [&](const std::string& stage, std::size_t done, std::size_t total) {
      if (o.progress) o.progress(stage, done, total);
    };
    bool want_strict = false;
    for (Protocol p : o.protocols) want_strict |= p == Protocol::strict;
    for (Selection m : o.methods)
      if (m == Selection::distinction && want_strict) R.need_strict(want_k2 ? all_scales : k1_scales);
    if (want_likelihood) R.need_likelihood(want_k2 ? all_scales : k1_scales, &raw);
    raw.clear();
    for (Selection m : o.methods)
      if (m == Selection::saliency) R.set_saliency(region_saliency(*impl_->db, !impl_->read_only, c, o.settings.threads));
    if (want_k2 || o.settings.sqrt_descriptors) R.need_norms();

    EvaluationReport rep;
    rep.classification = c.classification;
    rep.meshes = c.n;
    rep.names = c.names;
    rep.scales = c.ps.scales;
    std::vector<std::size_t> queries;
    for (std::size_t q = 0; q < c.n; ++q) {
      if (c.class_size[std::size_t(c.labels[q])] >= 2) queries.push_back(q);
      else ++rep.skipped;
    }
    rep.queries = queries.size();
    if (queries.empty()) return Status(ErrorCode::invalid_argument, "no class of '" + c.classification + "' has two members: nothing to evaluate");
    // Table II: the oracle's scale per query.
    rep.oracle_scale_counts.assign(c.S, 0);
    std::vector<std::pair<std::size_t, std::size_t>> oracle(c.n, {SIZE_MAX, SIZE_MAX});  // (scale, point)
    for (std::size_t q : queries) {
      double best = -1;
      for (std::size_t s = 0; s < c.S; ++s)
        for (std::size_t p = 0; p < c.P; ++p) {
          const double v = c.score[s][q * c.P + p];
          if (!std::isnan(v) && v > best) {
            best = v;
            oracle[q] = {s, p};
          }
        }
      if (oracle[q].first != SIZE_MAX) ++rep.oracle_scale_counts[oracle[q].first];
    }
    // The paper-protocol selections of each selecting method, kept for SQL (selection_status).
    if (!impl_->read_only) {
      std::ostringstream settings;
      settings << "{\"spacing\":" << o.settings.spacing << ",\"max_regions\":" << o.settings.max_regions
               << ",\"seed\":" << o.settings.seed << "}";
      detail::Transaction tx(*impl_->db);
      Statement del = impl_->prepare("delete_selection_set"), put = impl_->prepare("put_selection");
      Scratch w;
      bool k1 = false, k2 = false;
      for (std::size_t k : o.ks) (k == 1 ? k1 : k2) = true;
      for (Selection method : o.methods) {
        if (method == Selection::centroid || method == Selection::oracle || method == Selection::predicted) continue;
        for (int scope = 0; scope < 2; ++scope) {
          if ((scope == 0 && !k1) || (scope == 1 && !k2)) continue;
          std::ostringstream name;
          name << (scope == 0 ? "scale " : o.settings.max_over_scales ? "best scale" : "all scales");
          if (scope == 0) name << c.ps.scales[s1];
          del.reset();
          del.bind(1, c.run_id).bind(2, selection_name(method)).bind(3, name.str()).bind(4, settings.str()).run();
          for (std::size_t t = 0; t < c.n; ++t) {
            const std::vector<std::uint32_t> sel = R.select(t, method, scope == 0 ? 1 : 2, Protocol::paper, SIZE_MAX, w);
            for (std::size_t k = 0; k < sel.size(); ++k) {
              put.reset();
              put.bind(1, c.run_id).bind(2, selection_name(method)).bind(3, name.str()).bind(4, settings.str())
                  .bind(5, c.run_computed_at).bind(6, c.ids[t]).bind(7, c.hashes[t]).bind(8, std::int64_t(k))
                  .bind(9, c.region_ids[t * c.P + sel[k]]).run();
            }
          }
          ++rep.selection_sets;
        }
      }
      tx.commit();
    }
    std::vector<float> centroid;
    rep.load_seconds = seconds_since(t0);

    const unsigned threads = std::max(1u, o.settings.threads);
    std::vector<Scratch> scratch(threads);
    std::vector<TargetPoints> target_buffers(threads);
    const bool focused = o.settings.focus.active();
    bool want_centroid = o.settings.centroid_weight > 0;
    for (Selection m : o.methods) want_centroid |= m == Selection::centroid;
    if (want_centroid) centroid = centroid_distances(*impl_->db, c, threads);
    // The predicted part (its row, and the fusion of every other row) depends on the query
    // alone: computed once per query here, not once per row and seed.
    std::vector<float> predicted;
    bool want_predicted = o.settings.predicted_weight > 0;
    for (Selection m : o.methods) want_predicted |= m == Selection::predicted;
    if (want_predicted) {
      predicted.assign(c.n * c.n, 0.0f);
      detail::parallel_for(queries.size(), threads, 1, [&](std::size_t b, std::size_t e, unsigned) {
        std::vector<float> d, tmp;
        for (std::size_t qi = b; qi < e; ++qi) {
          predicted_distances(c, queries[qi], o.settings, d, tmp);
          std::copy(d.begin(), d.end(), predicted.begin() + std::ptrdiff_t(queries[qi] * c.n));
        }
      });
    }
    for (std::size_t qi = 0; qi < queries.size(); ++qi) rep.query_index.push_back(queries[qi]);
    // One leave-one-out pass of (method, K, protocol) under the retriever's seed.
    auto run_row = [&](Selection method, std::size_t K, Protocol protocol, const std::string& stage) {
      EvaluationRow row;
      row.method = method;
      row.k = K;
      row.protocol = protocol;
      std::vector<RetrievalScores> per(queries.size());
      std::vector<std::array<double, kRecallLevels>> prs(queries.size());
      if (o.keep_distances) row.distances.assign(c.n * c.n, 0.0f);
      std::atomic<std::size_t> done{0}, unmatched{0}, fell{0};
      // Matching by descriptors: every target's selection is the same for all queries except
      // under the strict protocol's distinction (the query is left out of its scores), so
      // one matcher (and FLANN index) serves the whole row; otherwise one per query.
      const bool by_descriptors = method != Selection::centroid && method != Selection::oracle && method != Selection::predicted &&
                                  (K > 1 || o.settings.sqrt_descriptors || focused);
      const bool per_query = method == Selection::distinction && protocol == Protocol::strict;
      const bool weighted = method == Selection::distinction && o.settings.target_weight > 0;
      std::optional<RegionMatcher> shared;
      if (by_descriptors && !per_query) {
        std::vector<std::vector<std::uint32_t>> sel(c.n);
        std::vector<std::vector<double>> val(c.n);
        for (std::size_t t = 0; t < c.n; ++t) sel[t] = R.select(t, method, K, protocol, SIZE_MAX, scratch[0], &val[t]);
        TargetPoints T;
        R.targets(sel, K, T, weighted ? &val : nullptr);
        shared = build_matcher(std::move(T), R.matcher_options(K));
      }
      detail::parallel_for(queries.size(), threads, 1, [&](std::size_t b, std::size_t e, unsigned wi) {
        Scratch& w = scratch[wi];
        std::vector<float> d, tmp;
        std::vector<std::vector<std::uint32_t>> sel(c.n);
        std::vector<std::vector<double>> val(c.n);
        std::vector<MatchPoint> qpoints;
        TargetPoints& buffers = target_buffers[wi];  // reused from query to query (per_query)
        for (std::size_t qi = b; qi < e; ++qi) {
          const std::size_t q = queries[qi];
          if (method == Selection::centroid) {
            d.assign(centroid.begin() + std::ptrdiff_t(q * c.n), centroid.begin() + std::ptrdiff_t((q + 1) * c.n));
          } else if (method == Selection::oracle) {
            const auto [s, p] = oracle[q];
            d.assign(c.n, kInfF);
            if (s != SIZE_MAX) {
              const float* row_p = c.prof[s].data() + (q * c.P + p) * c.n;
              d.assign(row_p, row_p + c.n);
            }
          } else if (method == Selection::predicted) {
            d.assign(predicted.begin() + std::ptrdiff_t(q * c.n), predicted.begin() + std::ptrdiff_t((q + 1) * c.n));
          } else if (!by_descriptors) {
            R.k1_from_profiles(q, method, protocol, d, w);
          } else {
            std::optional<RegionMatcher> own;
            if (per_query) {
              for (std::size_t t = 0; t < c.n; ++t) {
                if (t == q) {
                  sel[t].clear();
                  val[t].clear();
                } else {
                  sel[t] = R.select(t, method, K, protocol, q, w, &val[t]);
                }
              }
              R.targets(sel, K, buffers, weighted ? &val : nullptr);
              own = build_matcher(std::move(buffers), R.matcher_options(K));
            }
            const RegionMatcher& matcher = own ? *own : *shared;
            MatchStats stats;
            if (Status st = matcher.match(R.corpus_query(q, qpoints), K, d, nullptr, q, 1, &stats); !st.ok())
              fail(st.code(), st.message());
            unmatched += stats.unmatched + stats.fallback;
            fell += stats.fallback;
            if (own) buffers = own->release();
          }
          if ((o.settings.centroid_weight > 0 || o.settings.predicted_weight > 0) && method != Selection::centroid &&
              method != Selection::predicted && method != Selection::oracle) {
            std::vector<FusionPart> parts;
            if (o.settings.centroid_weight > 0) parts.push_back({centroid.data() + q * c.n, o.settings.centroid_weight});
            if (o.settings.predicted_weight > 0) parts.push_back({predicted.data() + q * c.n, o.settings.predicted_weight});
            fuse(d, q, parts, tmp);
          }
          score_query(c, q, d, per[qi], prs[qi]);
          if (o.keep_distances) {
            d[q] = 0;
            std::copy(d.begin(), d.end(), row.distances.begin() + std::ptrdiff_t(q * c.n));
          }
          if (wi == 0) progress(stage, done.load() + 1, queries.size());
          ++done;
        }
      });
      row.mean = mean_scores(per);
      row.per_query = std::move(per);
      for (std::size_t qi = 0; qi < queries.size(); ++qi)
        for (std::size_t k = 0; k < kRecallLevels; ++k) row.precision[k] += prs[qi][k];
      for (double& v : row.precision) v /= double(queries.size());
      row.unmatched = unmatched.load();
      row.fallback = fell.load();
      progress(stage, queries.size(), queries.size());
      return row;
    };
    for (Selection method : o.methods)
      for (std::size_t K : o.ks) {
        if ((method == Selection::centroid || method == Selection::oracle || method == Selection::predicted) && K != 1) continue;
        // Only distinction depends on the protocol; the others are computed once and reported
        // under each protocol asked for.
        const bool per_protocol = method == Selection::distinction;
        std::vector<EvaluationRow> made;
        for (Protocol protocol : o.protocols) {
          if (!per_protocol && !made.empty()) {
            EvaluationRow copy = made.front();
            copy.protocol = protocol;
            made.push_back(std::move(copy));
            continue;
          }
          const auto tr = Clock::now();
          const std::string stage = std::string(selection_name(method)) + " K=" + std::to_string(K) + " " + protocol_name(protocol);
          EvaluationRow row;
          if (method == Selection::random && o.seeds > 1) {
            // Every seed's row; the mean per query and overall, the spread of the row means.
            std::vector<EvaluationRow> each;
            for (std::size_t k = 0; k < o.seeds; ++k) {
              R.set_seed(o.settings.seed + k);
              each.push_back(run_row(method, K, protocol, stage + " seed " + std::to_string(o.settings.seed + k)));
            }
            R.set_seed(o.settings.seed);
            row = average_rows(each);
          } else {
            row = run_row(method, K, protocol, stage);
          }
          row.seconds = seconds_since(tr);
          made.push_back(std::move(row));
        }
        for (EvaluationRow& r : made) rep.rows.push_back(std::move(r));
      }
    return rep;
  });
}

// ---- Queries: targets prepared once, queried many times ----

struct PreparedRetrieval::Impl {
  const void* owner = nullptr;     // the Database::Impl it was prepared from
  RetrievalQuery o;
  std::string classification, db_path, fingerprint;
  std::int64_t classification_id = 0, run_id = 0;  // run_id: the distinction selected by (0: none)
  detail::ParameterSetInfo ps;
  SetRecipe recipe;
  std::size_t s1 = 0;
  std::vector<std::int64_t> ids;
  std::vector<std::string> names, class_names;
  std::vector<std::vector<std::uint32_t>> selected;  // per target: region point indices
  RegionMatcher matcher;
  // Fusion (RetrievalSettings::predicted_weight, centroid_weight): every descriptor of every
  // target ([scale] targets x points x dim, with squared norms) and the classes; the targets'
  // centroid descriptors (targets x dim).
  std::vector<int> labels;
  std::vector<std::vector<float>> all_desc, all_norm;
  std::vector<float> centroid;
  std::size_t centroid_dim = 0;
  double seconds = 0;
};

PreparedRetrieval::PreparedRetrieval() : impl_(std::make_unique<Impl>()) {}
PreparedRetrieval::PreparedRetrieval(PreparedRetrieval&&) noexcept = default;
PreparedRetrieval& PreparedRetrieval::operator=(PreparedRetrieval&&) noexcept = default;
PreparedRetrieval::~PreparedRetrieval() = default;
const RetrievalQuery& PreparedRetrieval::query() const { return impl_->o; }
std::size_t PreparedRetrieval::targets() const { return impl_->ids.size(); }
std::size_t PreparedRetrieval::target_regions() const { return impl_->matcher.points(); }
double PreparedRetrieval::seconds() const { return impl_->seconds; }

namespace {

// What the targets of a prepared retrieval were read from: the meshes with fresh descriptors
// of the parameter set (ids, contents) and their classes. A query compares it again.
std::string corpus_fingerprint(const detail::Connection& db, std::int64_t ps, std::int64_t cf) {
  std::ostringstream f;
  {
    Statement s = db.prepare(detail::statement("ranked_meshes"));
    s.bind(1, ps);
    while (s.step()) f << s.integer(0) << ':' << s.text(1) << ';';
  }
  std::vector<std::pair<std::int64_t, std::int64_t>> members;
  Statement s = db.prepare(detail::statement("class_members_of"));
  s.bind(1, cf);
  while (s.step()) members.emplace_back(s.integer(0), s.integer(1));
  std::sort(members.begin(), members.end());
  for (const auto& [m, c] : members) f << m << '=' << c << ';';
  return f.str();
}

std::unique_ptr<PreparedRetrieval::Impl> prepare(detail::Connection& db, bool writable, const std::string& path, const void* owner,
                          const RetrievalQuery& o) {
  const auto t0 = Clock::now();
  if (o.k == 0) fail(ErrorCode::invalid_argument, "--k must be at least 1");
  if (o.settings.max_regions != 0 && o.k > o.settings.max_regions)
    fail(ErrorCode::invalid_argument, "--k " + std::to_string(o.k) + " is larger than the " +
                                          std::to_string(o.settings.max_regions) + " regions selected per mesh (--regions)");
  if (o.method == Selection::centroid || o.method == Selection::oracle || o.method == Selection::predicted)
    fail(ErrorCode::invalid_argument, std::string("method '") + selection_name(o.method) +
                                          "' is an evaluation baseline (distinct eval), not a query method");
  LoadWhat what;
  what.descriptors = o.method == Selection::likelihood || o.settings.predicted_weight > 0;
  what.scores = o.method == Selection::distinction;
  Corpus c = load_corpus(db, path, o.parameter_set, o.classification, what);
  auto out = std::make_unique<PreparedRetrieval::Impl>();
  PreparedRetrieval::Impl& p = *out;
  p.owner = owner;
  p.o = o;
  p.classification = c.classification;
  p.classification_id = detail::resolve_classification(db, c.classification).id;
  p.db_path = path;
  p.run_id = c.run_id;
  p.ps = c.ps;
  p.recipe = set_recipe(db, c.ps.id);
  p.s1 = c.scale_of(o.settings.k1_scale);
  p.ids = c.ids;
  p.names = c.names;
  p.class_names = c.class_names;
  p.fingerprint = corpus_fingerprint(db, c.ps.id, p.classification_id);
  Retriever R(c, o.settings);
  if (o.method == Selection::likelihood) {
    std::vector<std::size_t> all(c.S);
    std::iota(all.begin(), all.end(), 0);
    R.need_likelihood(all);
  }
  if (o.method == Selection::saliency) R.set_saliency(region_saliency(db, writable, c, o.settings.threads));
  Scratch w;
  p.selected.resize(c.n);
  std::vector<std::vector<double>> values(c.n);
  for (std::size_t t = 0; t < c.n; ++t) p.selected[t] = R.select(t, o.method, o.k, Protocol::paper, SIZE_MAX, w, &values[t]);
  // The selected regions' descriptors (the scales the match uses), read region by region.
  const MatcherOptions mo = R.matcher_options(o.k);
  TargetPoints T;
  T.dim = c.dim;
  T.start.assign(c.n + 1, 0);
  for (std::size_t t = 0; t < c.n; ++t) T.start[t + 1] = T.start[t] + p.selected[t].size();
  const std::size_t M = T.start[c.n];
  T.desc.assign(c.S, {});
  for (std::size_t s : mo.scales) T.desc[s].resize(M * c.dim);
  T.points.resize(M);
  T.label = c.labels;
  if (o.method == Selection::distinction && o.settings.target_weight > 0)
    T.weight = Retriever::target_weights(values, o.settings.target_weight);
  {
    Statement s = db.prepare(detail::statement("region_descriptors"));
    for (std::size_t t = 0; t < c.n; ++t)
      for (std::size_t j = 0; j < p.selected[t].size(); ++j) {
        const std::size_t r = t * c.P + p.selected[t][j], row = T.start[t] + j;
        T.points[row] = Retriever::point(c.centres[r], c.normals[r], c.radius[t]);
        s.reset();
        s.bind(1, c.region_ids[r]);
        std::size_t got = 0;
        while (s.step()) {
          const std::size_t si = std::size_t(s.integer(0));
          const auto blob = s.blob(1);
          if (si >= c.S || blob.size() != c.dim * sizeof(float))
            fail(ErrorCode::corruption, c.names[t] + ": descriptor rows do not match the parameter set");
          ++got;
          if (T.desc[si].empty()) continue;
          float* dst = T.desc[si].data() + row * c.dim;
          std::memcpy(dst, blob.data(), blob.size());
          if (o.settings.sqrt_descriptors)
            for (std::size_t k = 0; k < c.dim; ++k) dst[k] = std::sqrt(std::max(0.0f, dst[k]));
        }
        if (got != c.S) fail(ErrorCode::corruption, c.names[t] + ": descriptors missing");
      }
  }
  p.matcher = build_matcher(std::move(T), mo);
  p.labels = c.labels;
  if (o.settings.predicted_weight > 0) {
    p.all_norm.resize(c.S);
    for (std::size_t s = 0; s < c.S; ++s) {
      if (o.settings.sqrt_descriptors) sqrt_all(c.desc[s]);
      p.all_norm[s].resize(c.n * c.P);
      for (std::size_t r = 0; r < c.n * c.P; ++r) {
        double a = 0;
        for (std::size_t k = 0; k < c.dim; ++k) a += double(c.desc[s][r * c.dim + k]) * c.desc[s][r * c.dim + k];
        p.all_norm[s][r] = float(a);
      }
    }
    p.all_desc = std::move(c.desc);
  }
  if (o.settings.centroid_weight > 0) {
    const HarmonicShapeDescriptor hsd(p.recipe.hsd);
    p.centroid_dim = hsd.info().dimension;
    std::vector<Mesh> meshes(c.n);
    for (std::size_t i = 0; i < c.n; ++i) meshes[i] = detail::read_geometry(db, c.ids[i], true);
    Result<std::vector<float>> x = centroid_descriptors(
        c.n, [&](std::size_t i) -> Result<Mesh> { return meshes[i]; }, hsd, std::max(1u, o.settings.threads));
    if (!x.ok()) fail(x.status().code(), "centroid descriptor: " + x.status().message());
    p.centroid = std::move(*x);
  }
  p.seconds = seconds_since(t0);
  return out;
}

// Fails unless `p` was prepared from this database and what it was prepared from is unchanged.
void check_prepared(const detail::Connection& db, const void* owner, const PreparedRetrieval::Impl& p) {
  if (p.owner != owner)
    fail(ErrorCode::invalid_argument, "this prepared retrieval belongs to another open database (" + p.db_path + ")");
  const std::string again = "prepare it again (distinct query reads the store afresh each time)";
  if (p.run_id != 0) {
    const std::vector<detail::RunRow> runs = detail::runs_for(db, p.ps.id, p.classification_id, "dcg", "exact");
    if (runs.empty() || runs.front().id != p.run_id || runs.front().state != "fresh")
      fail(ErrorCode::stale, "the distinction of classification '" + p.classification +
                                 "' it selected by has changed since the retrieval was prepared: " + again);
  }
  if (corpus_fingerprint(db, p.ps.id, p.classification_id) != p.fingerprint)
    fail(ErrorCode::stale, "the meshes or classes of '" + p.classification + "' have changed since the retrieval was prepared: " + again);
}

// What a query brings: descriptors at every scale of the parameter set ([scale][point][dim]),
// points and radius.
struct QueryInput {
  std::string name;
  std::int64_t self_id = 0;  // a stored mesh: left out of the targets
  std::vector<float> values;
  std::vector<Vec3> centres, normals;
  double radius = 0;
  std::vector<float> centroid;  // its centroid descriptor (centroid fusion)
};

// The query's profile rows against every target ([scale] P x n: the distance of each query
// descriptor to the closest descriptor of each target), by one product per scale and block.
std::vector<std::vector<float>> query_profile_rows(const PreparedRetrieval::Impl& p, const QueryInput& in, unsigned threads) {
  const std::size_t S = p.ps.scales.size(), P = p.ps.points, dim = p.ps.dimension, n = p.ids.size();
  std::vector<std::vector<float>> rows(S, std::vector<float>(P * n, kInfF));
  std::vector<float> qn(P);
  for (std::size_t s = 0; s < S; ++s) {
    const float* Q = in.values.data() + s * P * dim;
    for (std::size_t i = 0; i < P; ++i) {
      double a = 0;
      for (std::size_t k = 0; k < dim; ++k) a += double(Q[i * dim + k]) * Q[i * dim + k];
      qn[i] = float(a);
    }
    constexpr std::size_t kBlock = 16;  // targets per product
    detail::parallel_for(n, threads, kBlock, [&](std::size_t b, std::size_t e, unsigned) {
      std::vector<float> g(P * (e - b) * P);
      const std::size_t cols = (e - b) * P;
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, int(P), int(cols), int(dim), 1.0f, Q, int(dim),
                  p.all_desc[s].data() + b * P * dim, int(dim), 0.0f, g.data(), int(cols));
      for (std::size_t i = 0; i < P; ++i)
        for (std::size_t t = b; t < e; ++t) {
          float best = kInfF;
          for (std::size_t j = 0; j < P; ++j) {
            const std::size_t col = (t - b) * P + j;
            best = std::min(best, qn[i] + p.all_norm[s][t * P + j] - 2.0f * g[i * cols + col]);
          }
          rows[s][i * n + t] = std::sqrt(std::max(0.0f, best));
        }
    });
  }
  return rows;
}

RetrievalReport run_query(const PreparedRetrieval::Impl& p, QueryInput in) {
  const RetrievalQuery& o = p.o;
  const std::size_t S = p.ps.scales.size(), P = p.ps.points, dim = p.ps.dimension;
  if (in.values.size() != S * P * dim || in.centres.size() != P || in.normals.size() != P)
    fail(ErrorCode::invalid_argument, in.name + ": its descriptors do not match the parameter set");
  const auto t0 = Clock::now();
  if (o.settings.sqrt_descriptors) sqrt_all(in.values);
  detail::SingleThreadedBlas blas_guard;
  QueryPoints Q;
  for (std::size_t s = 0; s < S; ++s) Q.desc.push_back(in.values.data() + s * P * dim);
  std::vector<MatchPoint> points(P);
  for (std::size_t i = 0; i < P; ++i) points[i] = Retriever::point(in.centres[i], in.normals[i], in.radius);
  Q.points = points;
  std::size_t self = SIZE_MAX;
  for (std::size_t t = 0; t < p.ids.size(); ++t)
    if (p.ids[t] == in.self_id) self = t;
  std::vector<float> d;
  std::vector<Match> matches;
  if (Status st = p.matcher.match(Q, o.k, d, &matches, self, std::max(1u, o.settings.threads)); !st.ok())
    fail(st.code(), st.message());
  const std::size_t n = p.ids.size();
  std::vector<float> pd, cd, tmp;
  std::vector<FusionPart> parts;
  if (o.settings.centroid_weight > 0) {
    if (in.centroid.size() != p.centroid_dim) fail(ErrorCode::internal, in.name + ": no centroid descriptor for the fusion");
    cd.assign(n, 0.0f);
    for (std::size_t t = 0; t < n; ++t) {
      double a = 0;
      for (std::size_t k = 0; k < p.centroid_dim; ++k) a += std::pow(double(in.centroid[k]) - p.centroid[t * p.centroid_dim + k], 2);
      cd[t] = float(std::sqrt(a));
    }
    parts.push_back({cd.data(), o.settings.centroid_weight});
  }
  if (o.settings.predicted_weight > 0) {
    const std::vector<std::vector<float>> rows = query_profile_rows(p, in, std::max(1u, o.settings.threads));
    std::vector<const float*> ptr;
    for (const auto& r : rows) ptr.push_back(r.data());
    predicted_from_rows(ptr, P, p.labels, self, o.settings, pd, tmp);
    parts.push_back({pd.data(), o.settings.predicted_weight});
  }
  if (!parts.empty()) fuse(d, self, parts, tmp);
  RetrievalReport rep;
  rep.query = in.name;
  std::vector<std::uint64_t> keys;
  for (std::size_t t = 0; t < p.ids.size(); ++t)
    if (t != self) keys.push_back(rank_key(d[t], t));
  std::sort(keys.begin(), keys.end());
  rep.targets = keys.size();
  const std::size_t top = o.top == 0 ? keys.size() : std::min(o.top, keys.size());
  for (std::size_t i = 0; i < top; ++i) {
    const std::size_t t = std::size_t(keys[i] & 0xffffffffu);
    RetrievalResult r;
    r.mesh = p.names[t];
    r.class_name = p.class_names[t];
    r.cost = d[t];
    for (const Correspondence& c : matches[t].pairs)
      r.pairs.push_back({c.query, p.selected[t][c.target], o.k == 1 ? p.ps.scales[p.s1] : 0.0, c.cost});
    rep.results.push_back(std::move(r));
  }
  rep.seconds = seconds_since(t0);
  return rep;
}

}  // namespace

Result<std::vector<float>> Database::vertex_saliency(const std::string& mesh) {
  return detail::guarded([&]() -> Result<std::vector<float>> {
    Result<StoredMesh> m = this->mesh(mesh);
    if (!m.ok()) return m.status();
    Statement s = impl_->prepare("mesh_content_hash");
    s.bind(1, m->id);
    if (!s.step()) return Status(ErrorCode::not_found, "no mesh named '" + mesh + "'");
    const std::string hash = s.text(0);
    return vertex_saliencies(*impl_->db, !impl_->read_only, {m->id}, {hash}, {mesh}, {m->mesh}, 1).front();
  });
}

Result<PreparedRetrieval> Database::prepare_retrieval(const RetrievalQuery& query) {
  return detail::guarded([&]() -> Result<PreparedRetrieval> {
    PreparedRetrieval p;
    p.impl_ = prepare(*impl_->db, !impl_->read_only, impl_->path, impl_.get(), query);
    return p;
  });
}

Result<RetrievalReport> Database::retrieve(const std::string& mesh, const PreparedRetrieval& prepared) {
  return detail::guarded([&]() -> Result<RetrievalReport> {
    check_prepared(*impl_->db, impl_.get(), *prepared.impl_);
    Result<StoredDescriptors> d = descriptors(mesh, prepared.impl_->ps.id);
    if (!d.ok()) return d.status();
    Result<StoredRegions> r = regions(mesh, prepared.impl_->ps.id);
    if (!r.ok()) return r.status();
    QueryInput in;
    in.name = mesh;
    in.self_id = d->mesh_id;
    {
      // Its radius alone (the frame's record, not every mesh's row with its counts).
      Statement s = impl_->prepare("mesh_record_by_id");
      s.bind(1, d->mesh_id);
      if (!s.step()) return Status(ErrorCode::not_found, "no mesh named '" + mesh + "'");
      in.radius = s.real(5);
    }
    in.values = std::move(d->values);
    in.centres = std::move(r->centres);
    in.normals = std::move(r->normals);
    if (prepared.impl_->o.settings.centroid_weight > 0) {
      Result<StoredMesh> m = this->mesh(mesh);
      if (!m.ok()) return m.status();
      Result<std::vector<float>> c = centroid_descriptor(m->mesh, HarmonicShapeDescriptor(prepared.impl_->recipe.hsd));
      if (!c.ok()) return Status(c.status().code(), mesh + ": centroid descriptor: " + c.status().message());
      in.centroid = std::move(*c);
    }
    return run_query(*prepared.impl_, std::move(in));
  });
}

Result<RetrievalReport> Database::retrieve(const Mesh& mesh, const std::string& label, const PreparedRetrieval& prepared) {
  return detail::guarded([&]() -> Result<RetrievalReport> {
    check_prepared(*impl_->db, impl_.get(), *prepared.impl_);
    const PreparedRetrieval::Impl& p = *prepared.impl_;
    DescribeOptions opt;
    opt.sampling = p.recipe.sampling;
    opt.scales = p.ps.scales;
    HarmonicShapeDescriptor hsd(p.recipe.hsd);
    Result<MeshDescriptors> md = describe_mesh(mesh, hsd, opt);
    if (!md.ok()) return Status(md.status().code(), label + ": " + md.status().message());
    QueryInput in;
    in.name = label;
    in.values = std::move(md->values);
    in.radius = md->frame.radius_max;
    for (const SurfacePoint& sp : md->points) {
      in.centres.push_back(sp.position);
      in.normals.push_back(sp.normal);
    }
    if (p.o.settings.centroid_weight > 0) {
      Result<std::vector<float>> c = centroid_descriptor(mesh, hsd);
      if (!c.ok()) return Status(c.status().code(), label + ": centroid descriptor: " + c.status().message());
      in.centroid = std::move(*c);
    }
    return run_query(p, std::move(in));
  });
}

Result<RetrievalReport> Database::retrieve(const std::string& mesh, const RetrievalQuery& query) {
  Result<PreparedRetrieval> p = prepare_retrieval(query);
  if (!p.ok()) return p.status();
  return retrieve(mesh, *p);
}

Result<RetrievalReport> Database::retrieve(const Mesh& mesh, const std::string& label, const RetrievalQuery& query) {
  Result<PreparedRetrieval> p = prepare_retrieval(query);
  if (!p.ok()) return p.status();
  return retrieve(mesh, label, *p);
}

}  // namespace distinct
