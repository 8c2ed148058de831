// Retrieval over a corpus held in memory (paper Sec. 5, Table I; docs/retrieval.md "How it ranks"):
// the arrays the store loads (RetrievalCorpus), the selection of each target's regions by
// every method's score (distinction, strict distinction, random, likelihood, saliency),
// the matcher's targets, the query side's predicted part, the fusion of distances, and the
// leave-one-out evaluation loop (evaluate_corpus). Pure: no database, tested with corpora
// built by hand (tests/unit/retrieval_corpus_test.cpp). Internal; the store's
// Database::evaluate and prepare_retrieval are its users.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "distinct/evaluation.h"
#include "distinct/retrieval.h"
#include "distinction/strict.h"

namespace distinct::detail {

// What retrieval reads from a store: the classified meshes with descriptors of one parameter
// set, in one order (the store's: mesh id). Rows of n x P arrays are mesh * P + point.
struct RetrievalCorpus {
  std::size_t n = 0, P = 0, S = 0, dim = 0;
  std::vector<double> scales;                 // region radii / radius_max, per scale index
  std::vector<std::int64_t> ids;              // per mesh: its id in the store
  // Per mesh: the random selection's key, from its content (content_key): a mesh's random
  // regions are the same in every store that holds it, whatever id an ingest gave it.
  std::vector<std::uint64_t> keys;
  std::vector<int> labels;                    // dense class per mesh
  std::vector<std::size_t> class_size;        // per label
  std::vector<double> radius;                 // per mesh: radius_max
  std::vector<Vec3> centres, normals;         // n x P region centres and normals
  std::vector<std::vector<float>> desc;       // [scale] n x P x dim (when loaded)
  std::vector<std::vector<float>> prof;       // [scale] (n x P) x n: distance of region r to mesh l (when loaded)
  std::vector<std::vector<double>> score;     // [scale] n x P stored distinction, NaN: unrankable

  // The index of scale s; invalid_argument naming the scales when it is not one of them.
  std::size_t scale_of(double s) const;
};

// Uniform in [0, 1) per (seed, mesh key, point): the random selection's score.
double random_score(std::uint64_t seed, std::uint64_t mesh_key, std::size_t point);

// A mesh's random-selection key: the first 16 hex digits of its content hash (SHA-256, hex).
// invalid_argument for a hash that does not start with 16 hex digits.
std::uint64_t content_key(const std::string& content_hash);

// Least likely first: squared Mahalanobis distance of each of `rows` rows of x under a Gaussian
// fitted to all of them (the likelihood selection, paper Sec. 5).
std::vector<double> mahalanobis(const std::vector<float>& x, std::size_t rows, std::size_t dim);

void sqrt_all(std::vector<float>& v);

// The matcher's options for K under `set` (s1: the K = 1 scale's index, S scales).
MatcherOptions retrieval_matcher_options(const RetrievalSettings& set, std::size_t s1, std::size_t S, std::size_t K);

// RegionMatcher::build, failing (detail::fail) on an error.
RegionMatcher build_matcher(TargetPoints T, const MatcherOptions& m);

// Per-worker scratch of the selection.
struct SelectionScratch {
  std::vector<double> scores;
  std::vector<double> gain, ideal;  // strict_dcg's tables (dcg_tables)
  // The strict distinction of every region, [scale][region], for query strict_q of the
  // retriever strict_of, filled as selection and reverse evidence ask (-1: not yet computed):
  // each is computed once per query, not once per use.
  std::vector<double> strict;
  std::size_t strict_q = SIZE_MAX;
  const void* strict_of = nullptr;
};

// Selection, targets and K = 1 distances over one corpus (which must outlive it).
class Retriever {
 public:
  Retriever(const RetrievalCorpus& c, const RetrievalSettings& set) : c_(c), set_(set) {}

  // What the selections need, computed once: strict distinction of these scales (from the
  // profiles), the likelihood of these scales (of `raw` when given, else the corpus's
  // descriptors), the squared norms of every descriptor (for targets()), saliency at every
  // region centre (n x P).
  void need_strict(const std::vector<std::size_t>& scales);
  void need_likelihood(const std::vector<std::size_t>& scales, const std::vector<std::vector<float>>* raw = nullptr);
  void need_norms();
  // The other-class calibration of these scales (RetrievalSettings::calibrate), from the
  // profiles: per region its two smallest distances to meshes of another class, the mesh of
  // the smallest, and each scale's median of the smallest.
  void need_calibration(const std::vector<std::size_t>& scales);
  // The same from each region's nearest distances found elsewhere (n x P each: the smallest and
  // second smallest distance to a mesh of another class, +infinity for none; the mesh of the
  // smallest, UINT32_MAX for none), e.g. streamed from the store without the profiles in memory.
  void set_nearest_other(std::size_t s, const std::vector<float>& o1, const std::vector<float>& o2, std::vector<std::uint32_t> a1);
  // Region r's multiplier of its scale-s distances with corpus mesh q left out (SIZE_MAX:
  // none): the scale's median / r's distance to its nearest other-class mesh other than q.
  float calibration(std::size_t s, std::size_t r, std::size_t q) const;
  // Every mesh's place in every region's ranked list (reverse_evidence), every scale: 2 bytes
  // per profile entry, laid out by mesh so that one query's places are contiguous.
  void need_places();
  void set_saliency(std::vector<double> s) { saliency_ = std::move(s); }
  void set_seed(std::uint64_t seed) { set_.seed = seed; }
  const RetrievalSettings& settings() const { return set_; }

  // The regions of target t selected by `method` (K decides the scales scored), with q the
  // query under the strict protocol (SIZE_MAX: none left out). values (if given): the
  // selected regions' scores (NaN: none).
  std::vector<std::uint32_t> select(std::size_t t, Selection method, std::size_t K, Protocol protocol, std::size_t q,
                                    SelectionScratch& w, std::vector<double>* values = nullptr) const;

  // Corpus mesh q as a query: its descriptors at every scale and its points (in `points`).
  QueryPoints corpus_query(std::size_t q, std::vector<MatchPoint>& points) const;

  // A region centre and normal as the matcher's point (position in units of the radius).
  static MatchPoint point(const Vec3& x, const Vec3& n, double radius);

  // K = 1 distances from corpus mesh q by the stored profiles: d[t] = min over the selected
  // regions r of t of profile(r, q).
  void k1_from_profiles(std::size_t q, Selection method, Protocol protocol, std::vector<float>& d, SelectionScratch& w) const;

  // Reverse evidence of corpus mesh q (RetrievalSettings::reverse_weight): e[t] = the mean,
  // over target t's regions at every scale weighted by their `method` score^reverse_gamma
  // (distinction: strict with q left out under the strict protocol; random: its random
  // score), of dcg_gain(q's place in the region's ranked list of meshes), ties by mesh index;
  // 0 for q and for targets whose regions weigh nothing.
  void reverse_evidence(std::size_t q, Selection method, Protocol protocol, std::vector<float>& e, SelectionScratch& w) const;

  // How targets are matched for K: K = 1 compares the K = 1 scale's descriptors and keeps each
  // target point's single nearest query point; K >= 2 sums over every scale.
  MatcherOptions matcher_options(std::size_t K) const { return retrieval_matcher_options(set_, c_.scale_of(set_.research.k1_scale), c_.S, K); }

  // The selected regions of every target as the matcher's target points, written into T's
  // buffers (reused: 48 MB per query on the PSB subset, which fresh allocations would
  // page-fault in and zero every time).
  void targets(const std::vector<std::vector<std::uint32_t>>& selected, std::size_t K, TargetPoints& T) const;

  // T's scale weights (TargetPoints::scale_weight, alt_weight, alt_mesh) for these selected
  // regions at these scales, from need_calibration(); targets in corpus order.
  void calibrate_targets(const std::vector<std::vector<std::uint32_t>>& selected, const std::vector<std::size_t>& scales,
                         TargetPoints& T) const;

 private:
  const RetrievalCorpus& c_;
  RetrievalSettings set_;
  std::vector<StrictScale> strict_;
  std::vector<std::vector<double>> mahal_;
  std::vector<std::vector<float>> norm_;  // [scale] n x P (need_norms)
  struct Calibration {
    std::vector<float> w1, w2;       // n x P: the multiplier by the nearest, second nearest other-class mesh
    std::vector<std::uint32_t> a1;   // n x P: the nearest other-class mesh (UINT32_MAX: none)
  };
  std::vector<Calibration> calib_;  // [scale] (need_calibration)
  // [scale] n x (n x P): places_[s][l * n * P + r] = mesh l's place among the meshes region r
  // ranks (its own left out; by distance, ties by index), need_places.
  std::vector<std::vector<std::uint16_t>> places_;
  const Calibration& computed_calibration(std::size_t s) const;  // fails (internal) unless computed
  // Region r's strict distinction at scale s with query q left out (strict_dcg), from w's cache.
  double strict_at(std::size_t s, std::size_t r, std::size_t q, SelectionScratch& w) const;
  std::vector<double> saliency_;          // n x P, at the region centres
};

// The other-class calibration's running minimum: distance d to mesh l offered to a region
// whose two smallest so far are d1 <= d2, d1 to mesh a (ties: the lower mesh index).
inline void offer_nearest(float d, std::uint32_t l, float& d1, float& d2, std::uint32_t& a) {
  if (d < d1 || (d == d1 && l < a)) {
    d2 = d1;
    d1 = d;
    a = l;
  } else if (d < d2) {
    d2 = d;
  }
}

// ---- Fusion and the query side (fusion.cpp) ----

// The median of row[t] over the finite entries t != skip; 1 when there are none or it is not
// positive (a divisor that leaves the row as it is).
double median_except(const float* row, std::size_t n, std::size_t skip, std::vector<float>& tmp);

// Fusion: d[t] <- d[t] / median d + sum over the parts of w x part[t] / median part, medians
// over the query's finite entries (t != q); an infinite d stays infinite.
struct FusionPart {
  const float* row;
  double weight;
};
void fuse(std::vector<float>& d, std::size_t q, const std::vector<FusionPart>& parts, std::vector<float>& tmp);

// The "predicted" distances (paper Sec. 5's future work, the query side): the query's own
// descriptors ranked by predicted distinction, from its profile rows (rows[s]: P x n, the
// distance of each of its scale-s descriptors to the closest descriptor of each mesh): how each
// ranks the meshes' classes, the query's own class unknown and mesh `self` (the query, if
// stored; SIZE_MAX: none) left out. The best set.predicted_regions of them are each matched
// against every descriptor of their scale (their profile rows), divided by the row's median
// and summed into d (n).
void predicted_from_rows(const std::vector<const float*>& rows, std::size_t P, std::span<const int> labels, std::size_t self,
                         const RetrievalSettings& set, std::vector<float>& d, std::vector<float>& tmp);

// ---- The leave-one-out evaluation (evaluate.cpp) ----

// What evaluate_corpus needs beyond the corpus: the centroid distances (n x n, row = query;
// needed by the centroid row and the centroid fusion) and progress.
struct EvaluationInputs {
  const std::vector<float>* centroid = nullptr;
  std::function<void(const std::string& stage, std::size_t done, std::size_t total)> progress;
};

// Every (method, K, protocol) row of o over corpus c (descriptors loaded when a row matches
// by descriptors, profiles always), with R built on c and o.settings, its strict,
// likelihood, norms and saliency already computed for what o asks (prepare_retriever).
// Fills the report's queries, skipped, query_index, oracle_scale_counts and rows.
void evaluate_corpus(const RetrievalCorpus& c, Retriever& R, const EvaluationOptions& o, const EvaluationInputs& in,
                     EvaluationReport& rep);

// R's strict distinction, likelihood and norms for what o asks (saliency is the caller's:
// it needs the meshes). raw: the descriptors as computed, for the likelihood, when c's are
// square-rooted (empty: c's own).
void prepare_retriever(const RetrievalCorpus& c, Retriever& R, const EvaluationOptions& o,
                       const std::vector<std::vector<float>>& raw);

// What the rows of an evaluation need, from its methods, K, protocols and settings.
struct EvaluationNeeds {
  bool k2 = false;                  // a row with K >= 2
  bool strict_distinction = false;  // distinction under the strict protocol
  bool likelihood = false, saliency = false;
  bool centroid = false;            // the centroid row or the centroid fusion
  bool predicted = false;           // the predicted row or the predicted fusion
  bool descriptors = false;         // the corpus's descriptors (else profiles and scores suffice)
};
EvaluationNeeds evaluation_needs(const EvaluationOptions& o);

}  // namespace distinct::detail
