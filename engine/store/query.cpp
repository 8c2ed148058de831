// Queries against targets prepared once (Database::prepare_retrieval, Database::retrieve;
// paper Sec. 5, docs/retrieval.md "The default" and "Queries from the store"): each target's selected
// regions read from a stored target set (schema 8) while it is valid, else selected afresh
// from the corpus and stored; the query's descriptors matched by RegionMatcher, fused with the
// centroid and predicted parts when asked (retrieval/fusion.cpp).
#include <cblas.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <optional>
#include <sstream>
#include <unordered_map>

#include "distinct/evaluation.h"
#include "distinct/store.h"
#include "retrieval/retriever.h"
#include "retrieval/strict.h"
#include "store/corpus.h"
#include "store/database_impl.h"
#include "store/tables.h"
#include "util/blas.h"
#include "util/clock.h"
#include "util/failure.h"
#include "util/huge_pages.h"
#include "util/norms.h"
#include "util/parallel.h"
#include "util/sha256.h"
#include "util/text.h"

namespace distinct {

namespace {

using detail::build_matcher;
using detail::fail;
using detail::fuse;
using detail::FusionPart;
using detail::number_text;
using detail::predicted_from_rows;
using detail::rank_key;
using detail::retrieval_matcher_options;
using detail::Retriever;
using detail::sqrt_all;
using detail::squared_norm;
using detail::Statement;
using detail::Corpus;
using detail::LoadWhat;
using detail::load_corpus;
using detail::SetRecipe;
using detail::region_saliency;
using detail::stored_centroids;
constexpr float kInfF = std::numeric_limits<float>::infinity();
using detail::Clock;
using detail::seconds_since;

}  // namespace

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
  // Fusion (RetrievalSettings::predicted_weight, centroid_weight): the targets' classes, the
  // targets as ranked meshes (ids, content hashes, positions: a stored query's profile rows
  // are read by them), and their centroid descriptors (targets x dim).
  std::vector<int> labels;
  detail::RankedMeshes targets;
  std::vector<float> centroid;
  std::size_t centroid_dim = 0;
  bool from_target_set = false;  // the targets came from a stored target set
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
bool PreparedRetrieval::from_target_set() const { return impl_->from_target_set; }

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

// A target set (migrations/0008_target_sets.sql): every target's selected regions (point
// indices in the order taken, their selection scores) and, for the scales the match uses,
// their descriptors as stored (before --sqrt), squared norms and match points.
struct TargetSet {
  std::vector<std::vector<std::uint32_t>> selected;
  std::vector<std::vector<double>> values;
  TargetPoints targets;  // start, points, desc (the matched scales; the others empty)
};

// Where a target set is kept and what it must have been made from.
struct TargetSetKey {
  std::int64_t ps = 0, classification = 0, run_id = 0;  // run_id 0: not by distinction
  std::string selection, corpus_sha256;
};

std::string sha256_text(const std::string& s) {
  detail::Sha256 h;
  h.update(s.data(), s.size());
  return h.hex();
}

// Everything a target's selection depends on besides the targets and the run: the method,
// the scores it ranks by (K = 1: one scale's; else the mean or best over scales), the
// greedy selection's settings, and the seed (random, and the order of unscored regions).
std::string target_set_selection(const RetrievalQuery& o, const detail::ParameterSetInfo& ps) {
  std::ostringstream k;
  k << selection_name(o.method) << "; ";
  if (o.k == 1) k << "scale " << number_text(ps.scales[detail::scale_index(ps, o.settings.research.k1_scale)]);
  else k << (o.settings.research.max_over_scales ? "best scale" : "all scales");
  k << "; spacing " << number_text(o.settings.spacing) << "; regions " << o.settings.max_regions << "; seed " << o.settings.seed;
  if (o.settings.research.calibrate) k << "; calibrated";
  return k.str();
}

// The stored target set of `key` for targets `ids` (in order), or nothing when there is
// none, it was made from other targets or another run, or a row is malformed (derived data:
// selected afresh then). One pass, each blob copied once, straight into the matcher's arrays
// (reserved for `most` regions per target: no reallocation).
std::optional<TargetSet> read_target_set(const detail::Connection& db, const TargetSetKey& key, const std::vector<std::int64_t>& ids,
                                         std::size_t P, std::size_t dim, std::size_t most, const std::vector<std::size_t>& scales,
                                         bool calibrated) {
  Statement head = db.prepare(detail::statement("target_set_of"));
  head.bind(1, key.ps).bind(2, key.classification).bind(3, key.selection);
  if (!head.step()) return std::nullopt;
  const std::int64_t id = head.integer(0);
  const std::int64_t run = head.type(2) == SQLITE_NULL ? 0 : head.integer(2);
  if (head.text(1) != key.corpus_sha256 || run != key.run_id) return std::nullopt;
  const std::size_t n = ids.size(), S = scales.size(), top = scales.empty() ? 0 : *std::max_element(scales.begin(), scales.end());
  TargetSet set;
  set.selected.resize(n);
  set.values.resize(n);
  TargetPoints& T = set.targets;
  T.dim = dim;
  T.start.assign(n + 1, 0);
  T.points.reserve(n * most);
  T.desc.assign(top + 1, {});
  T.norm.assign(top + 1, {});
  if (calibrated) {
    T.scale_weight.assign(top + 1, {});
    T.alt_weight.assign(top + 1, {});
    T.alt_mesh.assign(top + 1, {});
  }
  for (std::size_t s : scales) {
    T.desc[s].reserve(n * most * dim);
    detail::advise_huge_pages(T.desc[s].data(), n * most * dim * sizeof(float));
    T.norm[s].reserve(n * most);
  }
  Statement s = db.prepare(detail::statement("target_set_meshes_of"));
  s.bind(1, id);
  std::size_t t = 0;
  for (; s.step(); ++t) {
    if (t >= n || s.integer(0) != ids[t]) return std::nullopt;
    const auto regions = s.blob(1), scores = s.blob(2), points = s.blob(3), desc = s.blob(4), norms = s.blob(5);
    const std::size_t k = regions.size() / sizeof(std::uint32_t);
    if (regions.size() != k * sizeof(std::uint32_t) || k > most || scores.size() != k * sizeof(double) ||
        points.size() != 6 * k * sizeof(float) || desc.size() != S * k * dim * sizeof(float) || norms.size() != S * k * sizeof(float))
      return std::nullopt;
    if (calibrated && k > 0) {
      // Per scale: k multipliers, k alternative multipliers, k nearest other-class targets.
      if (s.type(6) != SQLITE_BLOB) return std::nullopt;
      const auto cal = s.blob(6);
      if (cal.size() != 3 * S * k * sizeof(float)) return std::nullopt;
      const float* w = reinterpret_cast<const float*>(cal.data());
      const std::uint32_t* a = reinterpret_cast<const std::uint32_t*>(cal.data());
      for (std::size_t x = 0; x < S; ++x) {
        const std::size_t at = 3 * x * k;
        for (std::size_t j = 0; j < k; ++j) {
          if (!(w[at + j] >= 0) || !std::isfinite(w[at + j]) || !(w[at + k + j] >= 0) || !std::isfinite(w[at + k + j]) ||
              (a[at + 2 * k + j] >= n && a[at + 2 * k + j] != UINT32_MAX))
            return std::nullopt;
          T.scale_weight[scales[x]].push_back(w[at + j]);
          T.alt_weight[scales[x]].push_back(w[at + k + j]);
          T.alt_mesh[scales[x]].push_back(a[at + 2 * k + j]);
        }
      }
    }
    set.selected[t].resize(k);
    set.values[t].resize(k);
    T.start[t + 1] = T.start[t] + k;
    if (k == 0) continue;
    std::memcpy(set.selected[t].data(), regions.data(), regions.size());
    std::memcpy(set.values[t].data(), scores.data(), scores.size());
    for (std::uint32_t r : set.selected[t])
      if (r >= P) return std::nullopt;
    const float* pt = reinterpret_cast<const float*>(points.data());
    for (std::size_t j = 0; j < k; ++j) {
      MatchPoint m;
      for (int e = 0; e < 3; ++e) {
        m.position[e] = pt[6 * j + std::size_t(e)];
        m.normal[e] = pt[6 * j + 3 + std::size_t(e)];
      }
      T.points.push_back(m);
    }
    const float* d = reinterpret_cast<const float*>(desc.data());
    const float* nm = reinterpret_cast<const float*>(norms.data());
    for (std::size_t a = 0; a < S; ++a) {
      T.desc[scales[a]].insert(T.desc[scales[a]].end(), d + a * k * dim, d + (a + 1) * k * dim);
      T.norm[scales[a]].insert(T.norm[scales[a]].end(), nm + a * k, nm + (a + 1) * k);
    }
  }
  if (t != n) return std::nullopt;
  return set;
}

// Replaces the target set of `key` in one transaction.
constexpr std::size_t kTargetSetsKept = 4;
void write_target_set(detail::Connection& db, const TargetSetKey& key, const std::vector<std::int64_t>& ids,
                      const std::vector<std::size_t>& scales, const TargetSet& set) {
  const TargetPoints& T = set.targets;
  detail::Transaction tx(db);
  db.prepare(detail::statement("delete_target_set")).bind(1, key.ps).bind(2, key.classification).bind(3, key.selection).run();
  db.prepare(detail::statement("delete_orphan_target_set_meshes")).run();
  Statement head = db.prepare(detail::statement("put_target_set"));
  head.bind(1, key.ps).bind(2, key.classification).bind(3, key.selection).bind(4, key.corpus_sha256);
  if (key.run_id == 0) head.bind_null(5);
  else head.bind(5, key.run_id);
  head.run();
  const std::int64_t id = db.last_insert_rowid();
  // At most kTargetSetsKept sets per parameter set and classification, the newest: each holds
  // every target's selected descriptors (~70 MB at 907 meshes), and a user trying settings
  // would otherwise keep one per try. An evicted set is selected afresh when next used.
  db.prepare(detail::statement("evict_target_sets"))
      .bind(1, key.ps)
      .bind(2, key.classification)
      .bind(3, std::int64_t(kTargetSetsKept))
      .run();
  Statement put = db.prepare(detail::statement("put_target_set_mesh"));
  std::vector<float> points, desc, norms, cal;
  for (std::size_t t = 0; t < ids.size(); ++t) {
    const std::size_t first = T.start[t], k = T.start[t + 1] - first;
    points.clear();
    for (std::size_t j = 0; j < k; ++j) {
      const MatchPoint& m = T.points[first + j];
      points.insert(points.end(), {m.position[0], m.position[1], m.position[2], m.normal[0], m.normal[1], m.normal[2]});
    }
    desc.clear();
    norms.clear();
    for (std::size_t s : scales) {
      const float* d = T.desc[s].data() + first * T.dim;
      desc.insert(desc.end(), d, d + k * T.dim);
      norms.insert(norms.end(), T.norm[s].begin() + std::ptrdiff_t(first), T.norm[s].begin() + std::ptrdiff_t(first + k));
    }
    put.reset();
    put.bind(1, id).bind(2, ids[t]);
    put.bind_blob(3, set.selected[t].data(), k * sizeof(std::uint32_t));
    put.bind_blob(4, set.values[t].data(), k * sizeof(double));
    put.bind_blob(5, points.data(), points.size() * sizeof(float));
    put.bind_blob(6, desc.data(), desc.size() * sizeof(float));
    put.bind_blob(7, norms.data(), norms.size() * sizeof(float));
    if (T.scale_weight.empty()) {
      put.bind_null(8);
    } else {
      cal.clear();
      for (std::size_t s : scales) {
        const float* w1 = T.scale_weight[s].data() + first;
        const float* w2 = T.alt_weight[s].data() + first;
        const std::uint32_t* a1 = T.alt_mesh[s].data() + first;
        cal.insert(cal.end(), w1, w1 + k);
        cal.insert(cal.end(), w2, w2 + k);
        for (std::size_t j = 0; j < k; ++j) {
          float bits;
          std::memcpy(&bits, a1 + j, sizeof bits);
          cal.push_back(bits);
        }
      }
      put.bind_blob(8, cal.data(), cal.size() * sizeof(float));
    }
    put.run();
  }
  tx.commit();
}

// Every target's selection from the loaded corpus (regions, and the scores, descriptors or
// saliency the method ranks by), with the selected regions' descriptors read region by region
// and their squared norms.
TargetSet select_target_set(detail::Connection& db, bool writable, const Corpus& c, const RetrievalQuery& o,
                            const MatcherOptions& mo) {
  Retriever R(c, o.settings);
  if (o.method == Selection::likelihood) {
    std::vector<std::size_t> all(c.S);
    std::iota(all.begin(), all.end(), 0);
    R.need_likelihood(all);
  }
  if (o.method == Selection::saliency) R.set_saliency(region_saliency(db, writable, c, o.settings.threads));
  detail::SelectionScratch w;
  TargetSet set;
  set.selected.resize(c.n);
  set.values.resize(c.n);
  for (std::size_t t = 0; t < c.n; ++t) set.selected[t] = R.select(t, o.method, o.k, Protocol::paper, SIZE_MAX, w, &set.values[t]);
  TargetPoints& T = set.targets;
  T.dim = c.dim;
  T.start.assign(c.n + 1, 0);
  for (std::size_t t = 0; t < c.n; ++t) T.start[t + 1] = T.start[t] + set.selected[t].size();
  const std::size_t M = T.start[c.n];
  T.desc.assign(c.S, {});
  for (std::size_t s : mo.scales) T.desc[s].resize(M * c.dim);
  if (o.settings.research.calibrate) {
    std::vector<float> o1, o2;
    std::vector<std::uint32_t> a1;
    for (std::size_t s : mo.scales) {
      detail::nearest_other_class(db, c, s, o.allow_stale, o1, o2, a1);
      R.set_nearest_other(s, o1, o2, std::move(a1));
    }
    R.calibrate_targets(set.selected, mo.scales, T);
  }
  T.points.resize(M);
  Statement rd = db.prepare(detail::statement("region_descriptors"));
  for (std::size_t t = 0; t < c.n; ++t)
    for (std::size_t j = 0; j < set.selected[t].size(); ++j) {
      const std::size_t r = t * c.P + set.selected[t][j], row = T.start[t] + j;
      T.points[row] = Retriever::point(c.centres[r], c.normals[r], c.radius[t]);
      rd.reset();
      rd.bind(1, c.region_ids[r]);
      std::size_t got = 0;
      while (rd.step()) {
        const std::size_t si = std::size_t(rd.integer(0));
        const auto blob = rd.blob(1);
        if (si >= c.S || blob.size() != c.dim * sizeof(float))
          fail(ErrorCode::corruption, c.names[t] + ": descriptor rows do not match the parameter set");
        ++got;
        if (!T.desc[si].empty()) std::memcpy(T.desc[si].data() + row * c.dim, blob.data(), blob.size());
      }
      if (got != c.S) fail(ErrorCode::corruption, c.names[t] + ": descriptors missing");
    }
  T.norm.assign(c.S, {});
  for (std::size_t s : mo.scales) {
    T.norm[s].resize(M);
    for (std::size_t j = 0; j < M; ++j) T.norm[s][j] = squared_norm(T.desc[s].data() + j * c.dim, c.dim);
  }
  return set;
}

std::unique_ptr<PreparedRetrieval::Impl> prepare(detail::Connection& db, bool writable, const std::string& path, const void* owner,
                          const RetrievalQuery& o) {
  const auto t0 = Clock::now();
  if (o.k == 0) fail(ErrorCode::invalid_argument, "--k must be at least 1");
  if (o.settings.max_regions != 0 && o.k > o.settings.max_regions && !o.settings.research.fallback)
    fail(ErrorCode::invalid_argument, "--k " + std::to_string(o.k) + " is larger than the " +
                                          std::to_string(o.settings.max_regions) +
                                          " regions selected per mesh (--regions; the paper's matching, --plain, needs K of them)");
  if (o.method == Selection::centroid || o.method == Selection::oracle || o.method == Selection::predicted)
    fail(ErrorCode::invalid_argument, std::string("method '") + selection_name(o.method) +
                                          "' is an evaluation baseline (distinct eval), not a query method");
  if (o.settings.research.reverse_weight > 0)
    fail(ErrorCode::invalid_argument,
         "--reverse-weight is an evaluation option (distinct eval): it needs the query's place in every stored "
         "region's profile");
  // The meshes, classes and run first: enough to serve the targets from a stored target set.
  LoadWhat header;
  header.regions = false;
  header.scores = false;
  header.run = o.method == Selection::distinction || o.settings.research.calibrate;  // calibration reads the run's profiles
  header.allow_stale = o.allow_stale;
  Corpus c = load_corpus(db, path, o.parameter_set, o.classification, header);
  auto out = std::make_unique<PreparedRetrieval::Impl>();
  PreparedRetrieval::Impl& p = *out;
  p.owner = owner;
  p.o = o;
  p.classification = c.classification;
  p.classification_id = c.classification_id;
  p.db_path = path;
  p.run_id = c.run_id;
  p.ps = c.ps;
  p.recipe = {c.sampling, c.hsd};
  p.s1 = detail::scale_index(c.ps, o.settings.research.k1_scale);
  p.ids = c.ids;
  p.names = c.names;
  p.class_names = c.class_names;
  p.labels = c.labels;
  p.fingerprint = corpus_fingerprint(db, c.ps.id, p.classification_id);
  const MatcherOptions mo = retrieval_matcher_options(o.settings, p.s1, c.S, o.k);
  TargetSetKey key;
  key.ps = c.ps.id;
  key.classification = p.classification_id;
  key.selection = target_set_selection(o, c.ps);
  key.corpus_sha256 = sha256_text(p.fingerprint);
  key.run_id = c.run_id;
  const std::size_t most = o.settings.max_regions == 0 ? c.P : std::min(c.P, o.settings.max_regions);
  std::optional<TargetSet> set = read_target_set(db, key, c.ids, c.P, c.dim, most, mo.scales, o.settings.research.calibrate);
  p.from_target_set = set.has_value();
  if (!set) {
    // Select afresh: every region (and, for distinction, its stored score) of every target.
    LoadWhat what;
    what.descriptors = o.method == Selection::likelihood;
    what.scores = o.method == Selection::distinction;
    what.allow_stale = o.allow_stale;
    c = load_corpus(db, path, o.parameter_set, o.classification, what);
    set = select_target_set(db, writable, c, o, mo);
    // Stored if the write lock is free now (detail::try_write_derived): never waited for.
    if (writable) detail::try_write_derived(db, [&] { write_target_set(db, key, c.ids, mo.scales, *set); });
  }
  p.selected = std::move(set->selected);
  TargetPoints T = std::move(set->targets);
  if (o.settings.research.sqrt_descriptors) {
    for (auto& d : T.desc) sqrt_all(d);
    T.norm.clear();  // of the stored descriptors: the matcher computes those of the roots
  }
  p.matcher = build_matcher(std::move(T), mo);
  for (std::size_t t = 0; t < p.ids.size(); ++t) {
    p.targets.meshes.push_back({p.ids[t], c.hashes[t], c.radius[t]});
    p.targets.position.emplace(p.ids[t], t);
  }
  if (o.settings.research.centroid_weight > 0) {
    p.centroid_dim = HarmonicShapeDescriptor(p.recipe.hsd).info().dimension;
    p.centroid = stored_centroids(db, writable, c.ids, c.hashes, c.names, p.recipe.hsd, o.settings.threads);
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
    if (runs.empty() || runs.front().id != p.run_id || (runs.front().state != "fresh" && !p.o.allow_stale))
      fail(ErrorCode::stale, "the distinction of classification '" + p.classification +
                                 "' it selected by has changed since the retrieval was prepared: " + again);
  }
  if (corpus_fingerprint(db, p.ps.id, p.classification_id) != p.fingerprint)
    fail(ErrorCode::stale, "the meshes or classes of '" + p.classification + "' have changed since the retrieval was prepared: " + again);
}

using ProfileRows = std::vector<std::vector<float>>;  // [scale] P x n

// What a query brings: descriptors at every scale of the parameter set ([scale][point][dim]),
// points and radius.
struct QueryInput {
  std::string name;
  std::int64_t self_id = 0;  // a stored mesh: left out of the targets
  std::vector<float> values;
  std::vector<Vec3> centres, normals;
  double radius = 0;
  std::vector<float> centroid;  // its centroid descriptor (centroid fusion)
  ProfileRows rows;             // its profile rows (predicted fusion)
};

// The query's profile rows against every target ([scale] P x n: the distance of each query
// descriptor to the closest descriptor of each target; paper Sec. 3.2), what the predicted
// part ranks and sums (fusion.cpp, as in eval).
// A stored target's rows as recompute stored them (table profiles, read as recompute reads a
// mesh's rows: its own column 0), or nothing when a row is missing or of other contents (then
// computed).
std::optional<ProfileRows> stored_profile_rows(const detail::Connection& db, const PreparedRetrieval::Impl& p, std::size_t self) {
  ProfileRows rows(p.ps.scales.size());
  const std::size_t one[] = {self};
  for (std::size_t x = 0; x < rows.size(); ++x)
    if (!detail::read_profile_rows(db, p.ps, x, p.targets, one, rows[x])) return std::nullopt;
  return rows;
}

// Any query's rows, from the targets' descriptors streamed scale by scale in blocks (one
// product per block): memory stays a block, whatever the database's size.
ProfileRows computed_profile_rows(const detail::Connection& db, const PreparedRetrieval::Impl& p, const std::vector<float>& values,
                                  unsigned threads) {
  const std::size_t S = p.ps.scales.size(), P = p.ps.points, dim = p.ps.dimension, n = p.ids.size();
  if (values.size() != S * P * dim) fail(ErrorCode::invalid_argument, "the query's descriptors do not match the parameter set");
  // Region id -> target (the regions of the targets' fresh descriptors).
  std::unordered_map<std::int64_t, std::uint32_t> target_of;
  {
    Statement r = db.prepare(detail::statement("regions_of_set"));
    r.bind(1, p.ps.id);
    while (r.step()) {
      const std::size_t t = p.targets.find(r.integer(1));
      if (t != SIZE_MAX) target_of.emplace(r.integer(0), std::uint32_t(t));
    }
  }
  ProfileRows rows(S, std::vector<float>(P * n, kInfF));
  constexpr std::size_t kBlock = 4096;  // descriptors per product (8 MB at 512 floats)
  std::vector<float> block(kBlock * dim), bn(kBlock), qn(P), g;
  std::vector<std::uint32_t> owner(kBlock);
  Statement s = db.prepare(detail::statement("scale_descriptors"));
  for (std::size_t x = 0; x < S; ++x) {
    const float* Q = values.data() + x * P * dim;
    for (std::size_t i = 0; i < P; ++i) qn[i] = squared_norm(Q + i * dim, dim);
    float* row = rows[x].data();
    auto flush = [&](std::size_t m) {
      if (m == 0) return;
      g.resize(P * m);
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, int(P), int(m), int(dim), 1.0f, Q, int(dim), block.data(), int(dim), 0.0f,
                  g.data(), int(m));
      detail::parallel_for(P, threads, 16, [&](std::size_t b, std::size_t e, unsigned) {
        for (std::size_t i = b; i < e; ++i)
          for (std::size_t j = 0; j < m; ++j) {
            const float d2 = std::max(0.0f, qn[i] + bn[j] - 2.0f * g[i * m + j]);
            float& best = row[i * n + owner[j]];
            best = std::min(best, d2);
          }
      });
    };
    std::size_t m = 0;
    s.reset();
    s.bind(1, std::int64_t(x));
    while (s.step()) {
      const auto it = target_of.find(s.integer(0));
      if (it == target_of.end()) continue;
      const auto blob = s.blob(1);
      if (blob.size() != dim * sizeof(float)) fail(ErrorCode::corruption, "a descriptor of the wrong size");
      std::memcpy(block.data() + m * dim, blob.data(), blob.size());
      bn[m] = squared_norm(block.data() + m * dim, dim);
      owner[m] = it->second;
      if (++m == kBlock) {
        flush(m);
        m = 0;
      }
    }
    flush(m);
    for (float& v : rows[x]) v = std::sqrt(v);
  }
  return rows;
}

RetrievalReport run_query(const PreparedRetrieval::Impl& p, QueryInput in) {
  const RetrievalQuery& o = p.o;
  const std::size_t S = p.ps.scales.size(), P = p.ps.points, dim = p.ps.dimension;
  if (in.values.size() != S * P * dim || in.centres.size() != P || in.normals.size() != P)
    fail(ErrorCode::invalid_argument, in.name + ": its descriptors do not match the parameter set");
  const auto t0 = Clock::now();
  if (o.settings.research.sqrt_descriptors) sqrt_all(in.values);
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
  if (o.settings.research.centroid_weight > 0) {
    if (in.centroid.size() != p.centroid_dim) fail(ErrorCode::internal, in.name + ": no centroid descriptor for the fusion");
    cd.assign(n, 0.0f);
    for (std::size_t t = 0; t < n; ++t) {
      double a = 0;
      for (std::size_t k = 0; k < p.centroid_dim; ++k) a += std::pow(double(in.centroid[k]) - p.centroid[t * p.centroid_dim + k], 2);
      cd[t] = float(std::sqrt(a));
    }
    parts.push_back({cd.data(), o.settings.research.centroid_weight});
  }
  if (o.settings.research.predicted_weight > 0) {
    if (in.rows.size() != S) fail(ErrorCode::internal, in.name + ": no profile rows for the fusion");
    std::vector<const float*> ptr;
    for (const auto& r : in.rows) ptr.push_back(r.data());
    predicted_from_rows(ptr, P, p.labels, self, o.settings, pd, tmp);
    parts.push_back({pd.data(), o.settings.research.predicted_weight});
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
    const PreparedRetrieval::Impl& p = *prepared.impl_;
    const std::size_t self = p.targets.find(d->mesh_id);
    if (p.o.settings.research.centroid_weight > 0) {
      if (self != SIZE_MAX) {  // a target: its centroid descriptor is read already
        in.centroid.assign(p.centroid.begin() + std::ptrdiff_t(self * p.centroid_dim),
                           p.centroid.begin() + std::ptrdiff_t((self + 1) * p.centroid_dim));
      } else {
        Result<StoredMesh> m = this->mesh(mesh);
        if (!m.ok()) return m.status();
        Result<std::vector<float>> c = centroid_descriptor(m->mesh, HarmonicShapeDescriptor(p.recipe.hsd));
        if (!c.ok()) return Status(c.status().code(), mesh + ": centroid descriptor: " + c.status().message());
        in.centroid = std::move(*c);
      }
    }
    if (p.o.settings.research.predicted_weight > 0) {
      std::optional<ProfileRows> rows;
      if (self != SIZE_MAX) rows = stored_profile_rows(*impl_->db, p, self);
      in.rows = rows ? std::move(*rows) : computed_profile_rows(*impl_->db, p, in.values, std::max(1u, p.o.settings.threads));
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
    if (p.o.settings.research.centroid_weight > 0) {
      Result<std::vector<float>> c = centroid_descriptor(mesh, hsd);
      if (!c.ok()) return Status(c.status().code(), label + ": centroid descriptor: " + c.status().message());
      in.centroid = std::move(*c);
    }
    if (p.o.settings.research.predicted_weight > 0) in.rows = computed_profile_rows(*impl_->db, p, in.values, std::max(1u, p.o.settings.threads));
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
