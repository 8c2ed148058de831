// Queries against targets prepared once (Database::prepare_retrieval, Database::retrieve;
// paper Sec. 5, docs/retrieval.md "The default" and "Queries from the store"): each target's selected
// regions read from a stored target set (schema 8) while it is valid, else selected afresh
// from the corpus and stored; the query's descriptors matched by RegionMatcher, fused with the
// centroid and predicted parts when asked (retrieval/fusion.cpp).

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
#include "retrieval/nearest.h"
#include "retrieval/retriever.h"
#include "distinction/strict.h"
#include "store/corpus.h"
#include "store/database_impl.h"
#include "store/prepared_retrieval.h"
#include "store/tables.h"
#include "store/target_sets.h"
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
using detail::retrieval_matcher_options;
using detail::Retriever;
using detail::sqrt_all;
using detail::squared_norm;
using detail::Statement;
using detail::Corpus;
using detail::LoadWhat;
using detail::load_corpus;
using detail::region_saliency;
using detail::stored_centroids;
using detail::Clock;
using detail::seconds_since;

}  // namespace

PreparedRetrieval::PreparedRetrieval() : impl_(std::make_unique<Impl>()) {}
PreparedRetrieval::PreparedRetrieval(PreparedRetrieval&&) noexcept = default;
PreparedRetrieval& PreparedRetrieval::operator=(PreparedRetrieval&&) noexcept = default;
PreparedRetrieval::~PreparedRetrieval() = default;
const RetrievalQuery& PreparedRetrieval::query() const { return impl_->o; }
std::size_t PreparedRetrieval::targets() const { return impl_->ids.size(); }
std::size_t PreparedRetrieval::target_regions() const { return impl_->matcher.points(); }
double PreparedRetrieval::seconds() const { return impl_->seconds; }
bool PreparedRetrieval::from_target_set() const { return impl_->from_target_set; }

std::string detail::corpus_fingerprint(const detail::Connection& db, std::int64_t ps, std::int64_t cf) {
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

namespace {

using detail::TargetSet;
using detail::TargetSetKey;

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
  key.corpus_sha256 = detail::sha256_hex(p.fingerprint);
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

}  // namespace

Result<PreparedRetrieval> Database::prepare_retrieval(const RetrievalQuery& query) {
  return detail::guarded([&]() -> Result<PreparedRetrieval> {
    PreparedRetrieval p;
    p.impl_ = prepare(*impl_->db, !impl_->read_only, impl_->path, impl_.get(), query);
    return p;
  });
}

}  // namespace distinct
