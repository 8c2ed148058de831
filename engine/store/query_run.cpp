// Queries against a prepared retrieval (Database::retrieve; paper Sec. 5, docs/retrieval.md
// "Queries from the store"): a stored mesh's descriptors and profile rows as stored, a file's
// computed, matched against the prepared targets and fused with the centroid and predicted
// parts when asked (retrieval/fusion.cpp).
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
#include "retrieval/nearest.h"
#include "retrieval/retriever.h"
#include "distinction/strict.h"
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

#include "store/prepared_retrieval.h"

namespace distinct {

namespace {

using detail::fail;
using detail::fuse;
using detail::FusionPart;
using detail::predicted_from_rows;
using detail::rank_key;
using detail::Retriever;
using detail::sqrt_all;
using detail::Statement;
constexpr float kInfF = std::numeric_limits<float>::infinity();
using detail::Clock;
using detail::seconds_since;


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
  Statement s = db.prepare(detail::statement("scale_descriptors"));
  for (std::size_t x = 0; x < S; ++x) {
    detail::NearestPerOwner nearest(values.data() + x * P * dim, P, dim, n, rows[x], threads);
    s.reset();
    s.bind(1, std::int64_t(x));
    while (s.step()) {
      const auto it = target_of.find(s.integer(0));
      if (it == target_of.end()) continue;
      const auto blob = s.blob(1);
      if (blob.size() != dim * sizeof(float)) fail(ErrorCode::corruption, "a descriptor of the wrong size");
      nearest.add(blob.data(), it->second);
    }
    nearest.finish();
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
    detail::l2_distances(in.centroid.data(), p.centroid.data(), n, p.centroid_dim, cd.data());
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
