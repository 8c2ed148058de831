// Shape retrieval focused on distinctive regions, and its leave-one-out evaluation (paper
// Sec. 5, Table I, Figs. 11-12, Table II), over a store whose exact distinction is computed.
// Database::evaluate and Database::retrieve (distinct/store.h) run them; the algorithms are
// in engine/retrieval/ (selection, matching: distinct/retrieval.h).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "distinct/retrieval.h"

namespace distinct {

// How the regions representing each target mesh are chosen (Sec. 5), plus the two
// reference rows of Table I.
enum class Selection {
  distinction,  // highest stored distinction first
  random,       // seeded uniform order
  likelihood,   // least likely first under a Gaussian (full covariance) of the scale's descriptors
  saliency,     // most salient first: mesh saliency (Lee et al. 2005) at the region centre
  centroid,     // no regions: one global descriptor per mesh (K = 1 only)
  oracle,       // the query's own most distinctive descriptor over all scales (K = 1 only)
  predicted,    // the query's own descriptors of highest *predicted* distinction (its class unknown),
                // each matched against every descriptor of its scale (K = 1 only)
};
const char* selection_name(Selection s);
bool parse_selection(const std::string& name, Selection& out);

// Whose distinction the target regions carry when mesh q is the query.
enum class Protocol {
  strict,  // computed as if q were not in the database (no answer leaks into the selection)
  paper,   // the stored scores, q included (the paper's protocol)
};
const char* protocol_name(Protocol p);
// "strict", "paper" or "both" (strict, then paper) into `out`; false for any other name.
bool parse_protocols(const std::string& name, std::vector<Protocol>& out);

// The research settings of retrieval: what the default configuration was chosen with and what
// the experiments in research/ vary (`distinct eval --help-research`). Their defaults are the
// product's; a user changes them to reproduce an experiment, not to get a better ranking
// (docs/retrieval.md has the figures, research/HISTORY.md what each tried).
struct RetrievalResearch {
  // K = 1: the scale whose descriptors are matched (the paper's single-descriptor rows: 1.0).
  double k1_scale = 1.0;
  // K >= 2: a region is a surface point with descriptors at every scale; its selection score
  // is the mean over scales (max_over_scales: the largest); a correspondence costs the sum
  // over scales of the L2 distances; each selected target point keeps its `candidates`
  // cheapest query points.
  std::size_t candidates = 3;
  bool max_over_scales = false;
  // search = flann (RetrievalSettings::search): each query point's `neighbors` nearest selected
  // target points in a FLANN index visiting `checks` leaves.
  std::size_t neighbors = 32;
  int checks = 64;
  AnnParams index{.kind = AnnParams::Kind::kdtree};  // 8 randomized trees
  MatchCost cost;
  // Compare element-wise square roots of the descriptors (a Hellinger-like distance, which
  // weighs small harmonic energies up). K = 1 then goes through the descriptors instead of
  // the stored (plain L2) profiles.
  bool sqrt_descriptors = false;
  // Targets without a valid K-match are costed by the fallback (MatcherOptions::fallback)
  // instead of ranking last in index order (off only in the paper's matching, plain()).
  bool fallback = true;
  // Other-class calibration (docs/retrieval.md "The default"): a target region's descriptor
  // distance at each scale is divided by its distance to the closest mesh of another class
  // (from the stored profiles; the query itself left out), times that scale's median of
  // those, so a query counts as close to a region when it is closer than the region's
  // nearest other-class mesh, not merely close in descriptor units.
  bool calibrate = true;
  // Fusion with the global shape: a target's distance becomes cost / median cost + w x
  // centroid distance / median centroid distance (medians over the query's targets).
  double centroid_weight = 0.5;
  // Fusion with the query side (the "predicted" row: the query's own `predicted_regions`
  // descriptors of highest predicted distinction by `predicted_kind`, each against every
  // descriptor of its scale, i.e. the query's profile rows): + predicted_weight x its
  // distance / its median. The defaults (fallback, centroid 0.5, predicted 1 by class margin
  // over 60 descriptors) were chosen on the PSB training subset and confirmed on SHREC07.
  double predicted_weight = 1.0;
  std::size_t predicted_regions = 60;
  QueryPrediction predicted_kind = QueryPrediction::class_margin;
  // Reverse evidence (eval only: it needs the query's column of the stored profiles). Each
  // target region ranks every mesh (its profile row); the query's place in that list, as a
  // DCG gain (1 / log2(1 + place)), averaged over the target's regions at every scale with
  // weights = the region's selection score^reverse_gamma (distinction: strict under the
  // strict protocol; random: its random score; no other method), is how strongly the
  // target's regions retrieve the query. Distances become distance / (1 + reverse_weight x
  // evidence / its median over the query's targets). 0: off.
  double reverse_weight = 0;
  double reverse_gamma = 4;
};

// Selection and matching settings shared by evaluation and queries: what a user chooses, and
// the research settings beside them. RetrievalSettings{} is the one default everything ranks
// with (distinct query, distinct eval, Database::retrieve, prepare_retrieval, Python, SQL).
struct RetrievalSettings {
  // Greedy selection: minimum spacing of selected centres (x the target's radius_max) and the
  // most regions kept per target (0: no cap).
  double spacing = 0.3;
  std::size_t max_regions = 10;
  // Where candidate correspondences come from (MatcherOptions): every pair by matrix
  // products (exact), or a FLANN index over the selected target regions (approximate).
  CandidateSearch search = CandidateSearch::exhaustive;
  std::uint64_t seed = 1;  // random selection
  unsigned threads = 2;
  RetrievalResearch research;

  // These settings with this project's additions (calibration, fallback, the fusions, reverse
  // evidence) turned off: the paper's selection and matching (Sec. 5), for comparisons.
  RetrievalSettings as_plain() const {
    RetrievalSettings s = *this;
    s.research.fallback = false;
    s.research.calibrate = false;
    s.research.centroid_weight = 0;
    s.research.predicted_weight = 0;
    s.research.reverse_weight = 0;
    return s;
  }
  static RetrievalSettings plain() { return RetrievalSettings{}.as_plain(); }
};

struct EvaluationOptions {
  std::string classification;      // empty: the only one
  std::int64_t parameter_set = 0;  // 0: the only one
  std::vector<Selection> methods{Selection::distinction, Selection::random, Selection::likelihood,
                                 Selection::saliency, Selection::centroid, Selection::oracle};
  std::vector<std::size_t> ks{1, 3};
  std::vector<Protocol> protocols{Protocol::strict, Protocol::paper};
  RetrievalSettings settings;
  // Random selection is evaluated with seeds settings.seed .. settings.seed + seeds - 1; its
  // row is the mean (per query too), with the spread over seeds.
  std::size_t seeds = 1;
  bool keep_distances = false;     // fill EvaluationRow::distances (n x n float32 each)
  // Also evaluate distinction with settings.as_plain() (every other setting as given), into
  // EvaluationReport::plain_rows, and compare the two.
  bool against_plain = false;
  std::size_t resamples = 2000;    // bootstrap resamplings of the queries for the comparisons
  std::function<void(const std::string& stage, std::size_t done, std::size_t total)> progress;
};

struct EvaluationRow {
  Selection method = Selection::distinction;
  std::size_t k = 1;
  Protocol protocol = Protocol::strict;
  RetrievalScores mean;                                // micro average over the queries
  std::array<double, kRecallLevels> precision{};      // mean interpolated precision at recall 0.05 .. 1
  double seconds = 0;                                  // wall time of the row's leave-one-out
  std::vector<float> distances;                        // queries x meshes, row = query (keep_distances)
  std::vector<RetrievalScores> per_query;              // in EvaluationReport::query_index order
  std::size_t seeds = 1;                               // random: seeds averaged
  RetrievalScores seed_sd;                             // random: standard deviation of the mean over seeds
  std::size_t unmatched = 0;                           // (query, target) pairs without a valid K-match (random: per seed)
  std::size_t fallback = 0;                            // ... of which the fallback costed
};

// One paired comparison of an evaluation: "distinction - <other> K=<k> <protocol>" (other:
// a method's name, or "distinction --plain").
struct EvaluationComparison {
  std::string label;
  PairedComparison paired;
};

struct EvaluationReport {
  std::string classification;
  std::size_t meshes = 0;          // classified meshes with fresh descriptors: the database
  std::size_t queries = 0;         // ... whose class has another member
  std::size_t skipped = 0;         // ... whose class has no other member (not averaged)
  std::vector<std::string> names;  // mesh names, the order of the distance matrices
  std::vector<std::size_t> query_index;  // the queries, as indices into names
  std::vector<double> scales;
  std::vector<std::size_t> oracle_scale_counts;  // Table II: queries whose oracle descriptor is at each scale
  std::vector<EvaluationRow> rows;
  std::vector<EvaluationRow> plain_rows;         // against_plain: distinction with the plain settings
  // Paired over the queries (paired_comparison, seed 1): each distinction row against its
  // plain row, then against every other method's row of the same K and protocol.
  std::vector<EvaluationComparison> comparisons;
  std::size_t selection_sets = 0;  // paper-protocol selections stored (table selections), 0 if read-only
  double load_seconds = 0;
};

// The comparisons of a report's rows (EvaluationReport::comparisons, in that order).
std::vector<EvaluationComparison> compare_rows(const std::vector<EvaluationRow>& rows,
                                               const std::vector<EvaluationRow>& plain_rows, std::size_t resamples);

// One query against the store: a stored mesh (by name) or a mesh described on the fly.
struct RetrievalQuery {
  std::string classification;      // whose distinction selects the target regions; empty: the only one
  std::int64_t parameter_set = 0;
  Selection method = Selection::distinction;
  std::size_t k = 3;
  std::size_t top = 10;            // results returned (0: all)
  // Eval's default (RetrievalSettings{}); RetrievalSettings::plain() for the paper's matching.
  RetrievalSettings settings;
  // Serve from the classification's newest exact run even when it is stale (a relabel, an
  // added or removed mesh since): its scores as last computed, regions of meshes added since
  // unscored (chosen after every scored one). Off: a stale run is an ErrorCode::stale error.
  bool allow_stale = false;
};

struct RetrievalMatchPair {
  std::size_t query_point = 0, target_point = 0;  // point indices (regions.point_index)
  double scale = 0;                               // K = 1: the scale matched; K >= 2: 0 (all scales)
  double cost = 0;                                // the correspondence's descriptor cost
};

struct RetrievalResult {
  std::string mesh;
  std::string class_name;                         // in the classification ("" if unclassified)
  double cost = 0;                                // +infinity: no valid match
  std::vector<RetrievalMatchPair> pairs;
};

// Targets of one RetrievalQuery read and made ready once (Database::prepare_retrieval), for
// answering many queries (Database::retrieve with it). Movable; use it only with the
// Database that made it.
class PreparedRetrieval {
 public:
  PreparedRetrieval();
  PreparedRetrieval(PreparedRetrieval&&) noexcept;
  PreparedRetrieval& operator=(PreparedRetrieval&&) noexcept;
  ~PreparedRetrieval();
  const RetrievalQuery& query() const;
  std::size_t targets() const;          // meshes
  std::size_t target_regions() const;   // selected regions in all
  double seconds() const;               // time it took to prepare
  // Whether the targets came from a stored target set (table target_sets) rather than a
  // selection made afresh from every region, score and descriptor.
  bool from_target_set() const;
  struct Impl;

 private:
  friend class Database;
  std::unique_ptr<Impl> impl_;
};

struct RetrievalReport {
  std::string query;                              // its name, or the file path
  std::size_t targets = 0;
  std::vector<RetrievalResult> results;           // best first
  double seconds = 0;                             // matching only (data loaded before)
};

}  // namespace distinct
