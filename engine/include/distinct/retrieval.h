// The building blocks of the paper's retrieval application (Sec. 5): greedy selection of the
// regions that represent a target mesh, and the multi-point match of
// ../shared/reference/matching.md with its priority-driven search. The store-backed
// evaluation and query are in distinct/evaluation.h.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <span>
#include <vector>

#include "distinct/ann.h"
#include "distinct/descriptor.h"
#include "distinct/mesh.h"
#include "distinct/metrics.h"
#include "distinct/status.h"

namespace distinct {

// Precision at the 20 recall levels 0.05, 0.10, ..., 1.00 of one ranked list (`ranks`: 0-based
// ranks of the relevant models, ascending; class_size = C >= 1): at level r, the highest
// precision hits / (rank + 1) over the hits whose recall hits / C is at least r (0 beyond
// the last hit), the usual interpolation. Averaged over queries this is the PR curve.
inline constexpr std::size_t kRecallLevels = 20;
std::array<double, kRecallLevels> interpolated_precision(std::span<const std::uint32_t> ranks, std::size_t class_size);

// The Centroid baseline of Table I: one global descriptor per mesh (centroid_descriptor) and
// their n x n L2 distances, row-major. `mesh(i)` supplies mesh i (called from `threads`
// worker threads). Errors: the first failure, as mesh(i) reported it or "mesh i: ..." for
// the descriptor's.
// The global descriptors themselves, n x dimension row-major (the same mesh(i) and errors).
Result<std::vector<float>> centroid_descriptors(std::size_t n, const std::function<Result<Mesh>(std::size_t)>& mesh,
                                                const RegionDescriptor& descriptor, unsigned threads = 2);
Result<std::vector<float>> centroid_distance_matrix(std::size_t n, const std::function<Result<Mesh>(std::size_t)>& mesh,
                                                    const RegionDescriptor& descriptor, unsigned threads = 2);
// The same from the descriptors themselves (n x dimension, row-major).
Result<std::vector<float>> centroid_distance_matrix(std::vector<float> descriptors, std::size_t dimension, unsigned threads = 2);

// A paired comparison of two methods over the same queries: per statistic the mean of the
// per-query differences a - b, its 95% bootstrap confidence interval (percentile method,
// `resamples` resamplings of the queries, seeded), and the sign test's counts and two-sided
// p-value (ties dropped). Errors: invalid_argument when the sizes differ or are 0.
struct PairedStatistic {
  double mean = 0, low = 0, high = 0;
  std::size_t wins = 0, losses = 0;
  double sign_p = 1;
};
struct PairedComparison {
  PairedStatistic nearest_neighbor, first_tier, second_tier, e_measure, dcg;
  std::size_t queries = 0;
};
Result<PairedComparison> paired_comparison(std::span<const RetrievalScores> a, std::span<const RetrievalScores> b,
                                           std::size_t resamples = 2000, std::uint64_t seed = 1);

// ---- Selection (Sec. 5): which regions represent a target mesh ----

// Greedy selection: repeatedly takes the highest-scoring remaining region whose centre lies
// at least `min_spacing` (Euclidean) from every centre already taken, until none is left or
// `max_count` are taken (0: no cap). Equal scores go to the lower index; NaN scores are never
// taken (give them a score to make them eligible). Returns region indices in the order taken.
// REQUIRES: scores.size() == centres.size().
std::vector<std::uint32_t> select_regions(std::span<const double> scores, std::span<const Vec3> centres,
                                          double min_spacing, std::size_t max_count);

// ---- Mesh saliency (Lee, Varshney, Jacobs 2005): the "saliency" selection's score ----

// Saliency of every vertex (retrieval/saliency.cpp says how it is computed; larger = more
// salient). Errors: invalid_argument for a mesh without triangles or extent.
Result<std::vector<float>> mesh_saliency(const Mesh& mesh);
// The saliency at each centre: that of the nearest vertex (NaN if the sizes disagree).
std::vector<double> saliency_at(const Mesh& mesh, std::span<const float> saliency, std::span<const Vec3> centres);

// ---- Multi-point matching (Sec. 5, ../shared/reference/matching.md) ----

// A feature point of a mesh for matching: its position divided by the mesh radius and its
// unit normal (orientation ignored: only |cosines| enter the cost).
struct MatchPoint {
  Vec3 position{};
  Vec3 normal{};
};

// One correspondence: query point `query` (index into the query's points) with target point
// `target` (index into the target's points), at descriptor cost `cost` >= 0.
struct Correspondence {
  std::uint32_t query = 0, target = 0;
  float cost = 0;
};

// The cost of a K-match (a set of K correspondences with distinct query and distinct target
// points) is
//   sum of the correspondences' descriptor costs
//   + distance_weight x sum over pairs of |dq - dt| / max(dq, dt)     (inter-feature distances)
//   + normal_weight x sum over pairs of the mean of | |n1.n2| - |m1.m2| |, | |n1.u| - |m1.v| |,
//     | |n2.u| - |m2.v| |   (normals against each other and against the unit vectors u, v
//     joining the pair on the query and the target),
// and a pair whose distance term exceeds max_distance_ratio, or whose query or target points
// are closer than min_separation (radii), makes the match invalid. Every term is >= 0, so a
// partial match's cost bounds every completion of it from below: that is what lets the
// priority-driven search prune and still return the optimum.
struct MatchCost {
  double distance_weight = 1.0;
  double normal_weight = 0.5;
  double max_distance_ratio = 0.5;
  double min_separation = 0.0;
};

struct Match {
  double cost = 0;                     // +infinity when no valid K-match exists
  std::vector<Correspondence> pairs;   // the K correspondences, by ascending target point
  std::size_t expanded = 0;            // partial matches popped (search effort)
};

// The cheapest valid K-match among `candidates`, by priority-driven search: a queue of
// partial matches ordered by cost, each extended only by correspondences to target points of
// higher index (so each set is built once); the first complete match popped is optimal, and
// partial matches that cannot beat the best complete one found are dropped. Equal costs are
// resolved toward the match found first. Errors: invalid_argument when K == 0 or a
// candidate's index is out of range.
Result<Match> best_match(std::span<const Correspondence> candidates, std::span<const MatchPoint> query,
                         std::span<const MatchPoint> target, std::size_t K, const MatchCost& cost = {});

// The same by enumerating every K-subset (for tests: the answer's cost must be equal).
Result<Match> best_match_brute_force(std::span<const Correspondence> candidates, std::span<const MatchPoint> query,
                                     std::span<const MatchPoint> target, std::size_t K, const MatchCost& cost = {});

// ---- One query against many targets: candidates, then best_match per target ----

// Where a query's candidate correspondences come from.
enum class CandidateSearch {
  exhaustive,  // every (query point, target point) cost by matrix products: exact
  flann,       // each query point's nearest target points in a FLANN index (approximate)
};
const char* candidate_search_name(CandidateSearch s);
bool parse_candidate_search(const std::string& name, CandidateSearch& out);

// ---- The query side (the paper's Sec. 5 future work: "improving the selection of descriptors
// from the query shape"): how distinctive each query point is likely to be, predicted from
// how its descriptors match the labelled targets (the query's own class is unknown) ----

// How a query point's distinction is predicted from best[i * n + t], the cost of its cheapest
// correspondence with target t (min over t's points; +infinity: none), and the targets' classes.
enum class QueryPrediction {
  none,
  // max over classes c of DCG_c - E[DCG_c]: the DCG the ranked list of targets (by best[i, .])
  // would score if the query were in class c, less what a random order scores for a class of
  // that size. High when one class's targets come first: the point retrieves a class.
  excess_dcg,
  // max over classes of the z-score of sum_c = the summed DCG gains of class c's targets,
  // under a random order (mean n_c g, variance n_c var(g) (N - n_c) / (N - 1), g the gains
  // of the N ranks): excess DCG made comparable across class sizes.
  dcg_z,
  // 1 - d1 / d2, d1 and d2 the cheapest correspondences with targets of the best and of the
  // second-best class: Lowe's ratio test, taken between classes instead of between points.
  class_margin,
};
const char* query_prediction_name(QueryPrediction p);
bool parse_query_prediction(const std::string& name, QueryPrediction& out);

// best: P x n (row = query point); labels: n classes (>= 0; negative: unlabelled, ignored);
// targets with skip[t] != 0 (if given) are left out. Returns one prediction per query point, NaN
// where no class is reachable. Errors: invalid_argument on mismatched sizes.
Result<std::vector<double>> predict_query_points(std::span<const float> best, std::size_t P, std::span<const int> labels,
                                                 QueryPrediction kind, std::span<const std::uint8_t> skip = {});

struct MatcherOptions {
  // A correspondence costs the sum over these scales (indices into the descriptor arrays) of
  // the L2 distances of its two points' descriptors. Empty: every scale given.
  std::vector<std::size_t> scales;
  // Each target point keeps its `candidates` cheapest query points among those found.
  std::size_t candidates = 3;
  CandidateSearch search = CandidateSearch::exhaustive;
  // flann: an index over the target points' descriptors of the cost's scales, concatenated
  // (the L2 distance there ranks pairs nearly as the summed cost does); each query point looks
  // up its `neighbors` nearest target points, visiting at most `checks` leaves, and the pairs
  // found are then costed exactly. Targets with fewer than K points found get no match.
  std::size_t neighbors = 64;
  int checks = 512;
  AnnParams index;
  MatchCost cost;
  // A target with no valid K-match (the inter-feature distance ratio rejects every set, or it
  // has fewer than K points) gets the best match with the ratio constraint lifted (its
  // distance terms still count), or, failing that, its best match of as many points as it has,
  // scaled by K / k; without fallback it gets +infinity and ranks last.
  bool fallback = false;
};

// The target side: target t owns points [start[t], start[t + 1]) of `points` and of each
// desc[s] (M x dim, row-major; scales the cost does not use may be empty). norm[s] may hold
// the rows' squared norms (accumulated in double) when the caller has them; else computed.
struct TargetPoints {
  std::size_t dim = 0;
  std::vector<std::size_t> start;
  std::vector<std::vector<float>> desc;
  std::vector<MatchPoint> points;
  std::vector<std::vector<float>> norm;
  // Optional, per scale (empty: none at that scale): a multiplier of each point's descriptor
  // distance at that scale before the scales are summed, `scale_weight[s][j]`, except when
  // the match call's `skip` is `alt_mesh[s][j]`, then `alt_weight[s][j]` (the other-class
  // calibration, RetrievalSettings::calibrate: the nearest other-class mesh of a target
  // region may be the query itself, which a leave-one-out query must not see).
  std::vector<std::vector<float>> scale_weight, alt_weight;
  std::vector<std::vector<std::uint32_t>> alt_mesh;
};

// What a match() call did besides the costs.
struct MatchStats {
  std::size_t fallback = 0;        // targets costed by the fallback
  std::size_t unmatched = 0;       // targets left at +infinity (skip excluded)
};

// The query side: its points and, per scale, their descriptors (points x dim).
struct QueryPoints {
  std::vector<const float*> desc;
  std::span<const MatchPoint> points;
};

// Matches queries against a fixed set of targets (built once: the FLANN index, descriptor
// norms). Thread-safe for concurrent match() calls.
class RegionMatcher {
 public:
  RegionMatcher();
  RegionMatcher(RegionMatcher&&) noexcept;
  RegionMatcher& operator=(RegionMatcher&&) noexcept;
  ~RegionMatcher();

  // Errors: invalid_argument on inconsistent sizes or options.
  static Result<RegionMatcher> build(TargetPoints targets, const MatcherOptions& options);

  std::size_t targets() const;
  std::size_t points() const;  // M
  const MatcherOptions& options() const;
  // Gives the targets back (their buffers, for reuse by the next build), leaving no targets.
  TargetPoints release();

  // cost[t]: the best K-match's cost with target t (+infinity: no valid K-match, and for
  // target `skip`); matches (if given): per target, with pairs' `target` the index among that
  // target's own points. `threads` workers split the targets. Errors: invalid_argument on
  // K == 0 or a query without points or descriptors of a cost scale.
  Status match(const QueryPoints& query, std::size_t K, std::vector<float>& cost, std::vector<Match>* matches = nullptr,
               std::size_t skip = SIZE_MAX, unsigned threads = 1, MatchStats* stats = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace distinct
