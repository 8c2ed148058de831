// The library's read side (store.h, "Reading back what the store holds"): stored meshes,
// regions, descriptors, distinction scores (paper Sec. 3.3) and vertex maps (Sec. 3.4), with
// the freshness of the run they come from, so that an app is never handed stale scores
// without being told. Table access goes through store/tables*.cpp and sql/statements.sql.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <unordered_map>

#include "distinct/distinction.h"
#include "store/ann_store.h"
#include "store/database_impl.h"
#include "store/schema.h"
#include "store/tables.h"
#include "util/failure.h"

namespace distinct {

using detail::fail;
using detail::guarded;
using detail::Statement;

namespace {

// The mesh of a stepped mesh_record_by_* row, with its geometry.
StoredMesh mesh_from(const detail::Connection& db, const Statement& s) {
  StoredMesh m;
  m.id = s.integer(0);
  m.name = s.text(1);
  m.frame.centre = {s.real(2), s.real(3), s.real(4)};
  m.frame.radius_max = s.real(5);
  m.frame.radius_rms = s.real(6);
  m.frame.area = s.real(7);
  m.mesh = detail::read_geometry(db, m.id, true);
  return m;
}

std::int64_t mesh_id(const detail::Connection& db, const std::string& name) {
  Statement s = db.prepare(detail::statement("mesh_by_name"));
  s.bind(1, name);
  if (!s.step()) fail(ErrorCode::not_found, "no mesh named '" + name + "'");
  return s.integer(0);
}

// The regions of one mesh for a parameter set, by point index (normals only when asked for).
// Fails not_found when it has none, corruption when point indices are not 0..n-1.
void read_mesh_regions(const detail::Connection& db, const std::string& mesh, std::int64_t mesh_id, std::int64_t ps,
                       std::vector<std::int64_t>& ids, std::vector<Vec3>& centres, std::vector<Vec3>* normals) {
  Statement s = db.prepare(detail::statement("regions_of_mesh"));
  s.bind(1, mesh_id).bind(2, ps);
  while (s.step()) {
    if (std::size_t(s.integer(1)) != ids.size()) fail(ErrorCode::corruption, mesh + ": region point indices are not 0..n-1");
    ids.push_back(s.integer(0));
    centres.push_back({float(s.real(2)), float(s.real(3)), float(s.real(4))});
    if (normals) normals->push_back({float(s.real(5)), float(s.real(6)), float(s.real(7))});
  }
  if (ids.empty())
    fail(ErrorCode::not_found, mesh + ": no regions for parameter set " + std::to_string(ps) +
                                   " (ingest it with that set's parameters)");
}

bool descriptors_fresh(const detail::Connection& db, std::int64_t mesh, std::int64_t ps) {
  Statement s = db.prepare(detail::statement("descriptor_freshness"));
  s.bind(1, mesh).bind(2, ps);
  return s.step() && s.type(0) != SQLITE_NULL && s.integer(0) != 0;
}

// The run a query names (fresh preferred, then newest), its freshness checked. Fails
// not_found / stale.
RunInfo open_run(const detail::Connection& db, const detail::ParameterSetInfo& ps, const ScoreQuery& q) {
  const detail::ClassificationInfo cf = detail::resolve_classification(db, q.classification);
  const std::vector<detail::RunRow> runs = detail::runs_for(db, ps.id, cf.id, measure_name(q.measure), q.method);
  if (runs.empty())
    fail(ErrorCode::not_found, std::string("no distinction (") + measure_name(q.measure) +
                                   (q.method.empty() ? "" : ", " + q.method) + ") of classification '" + cf.name +
                                   "' for parameter set " + std::to_string(ps.id) + ": run `distinct recompute` first");
  const detail::RunRow& row = runs.front();
  RunInfo r;
  r.run_id = row.id;
  r.classification = row.classification;
  r.measure = row.measure;
  r.method = row.method;
  r.neighbors = std::size_t(row.neighbors);
  r.computed_at = row.computed_at;
  r.state = row.state;
  r.sigma = row.sigma;
  r.fresh = r.state == "fresh";
  if (!r.fresh && !q.allow_stale)
    fail(ErrorCode::stale, "the distinction of classification '" + cf.name + "' is " + r.state +
                               " (computed " + r.computed_at + "): run `distinct recompute`, or allow stale scores");
  return r;
}

// What region_scores and vertex_map read: the mesh, the scale, and the run (checked).
struct ScoreSource {
  detail::ParameterSetInfo ps;
  std::size_t scale = 0;
  std::int64_t mesh = 0;
  RunInfo run;
};

ScoreSource score_source(const detail::Connection& db, const std::string& mesh, const ScoreQuery& q) {
  ScoreSource s;
  s.ps = detail::resolve_parameter_set(db, q.parameter_set);
  s.scale = detail::scale_index(s.ps, q.scale);
  s.mesh = mesh_id(db, mesh);
  s.run = open_run(db, s.ps, q);
  return s;
}

// The source run's scores of the mesh's regions at its scale, by point index, into `scores`
// (sized to the regions; empty where unrankable or not stored), through the prepared
// scores_of_mesh statement. Returns how many rows the run holds for the mesh at that scale.
std::size_t read_mesh_scores(Statement& s, const ScoreSource& src, std::vector<std::optional<double>>& scores) {
  std::size_t rows = 0;
  s.bind(1, src.mesh).bind(2, src.ps.id).bind(3, src.run.run_id).bind(4, std::int64_t(src.scale));
  while (s.step()) {
    const std::size_t p = std::size_t(s.integer(0));
    if (p < scores.size() && s.type(1) != SQLITE_NULL) scores[p] = s.real(1);
    ++rows;
  }
  return rows;
}

}  // namespace

DescriptorSet ScaleDescriptors::set() const {
  DescriptorSet s;
  s.data = values;
  s.dimension = dimension;
  s.mesh_offsets.resize(mesh_ids.size() + 1);
  for (std::size_t l = 0; l <= mesh_ids.size(); ++l) s.mesh_offsets[l] = l * points;
  return s;
}

Result<StoredMesh> Database::mesh(const std::string& name) {
  return guarded([&]() -> Result<StoredMesh> {
    Statement s = impl_->prepare("mesh_record_by_name");
    s.bind(1, name);
    if (!s.step()) return Status(ErrorCode::not_found, "no mesh named '" + name + "'");
    return mesh_from(*impl_->db, s);
  });
}

Result<StoredMesh> Database::mesh(std::int64_t id) {
  return guarded([&]() -> Result<StoredMesh> {
    Statement s = impl_->prepare("mesh_record_by_id");
    s.bind(1, id);
    if (!s.step()) return Status(ErrorCode::not_found, "no mesh with id " + std::to_string(id));
    return mesh_from(*impl_->db, s);
  });
}

Result<StoredRegions> Database::regions(const std::string& mesh, std::int64_t parameter_set) {
  return guarded([&]() -> Result<StoredRegions> {
    const detail::ParameterSetInfo ps = detail::resolve_parameter_set(*impl_->db, parameter_set);
    StoredRegions r;
    r.mesh_id = mesh_id(*impl_->db, mesh);
    r.parameter_set_id = ps.id;
    r.scales = ps.scales;
    read_mesh_regions(*impl_->db, mesh, r.mesh_id, ps.id, r.region_ids, r.centres, &r.normals);
    r.fresh = descriptors_fresh(*impl_->db, r.mesh_id, ps.id);
    return r;
  });
}

Result<StoredDescriptors> Database::descriptors(const std::string& mesh, std::int64_t parameter_set, std::optional<double> scale) {
  return guarded([&]() -> Result<StoredDescriptors> {
    const detail::ParameterSetInfo ps = detail::resolve_parameter_set(*impl_->db, parameter_set);
    StoredDescriptors d;
    d.mesh_id = mesh_id(*impl_->db, mesh);
    d.parameter_set_id = ps.id;
    d.points = ps.points;
    d.dimension = ps.dimension;
    std::vector<std::size_t> listed(ps.scales.size(), SIZE_MAX);  // scale index -> position in the result
    if (scale) {
      d.scale_indices = {detail::scale_index(ps, *scale)};
    } else {
      for (std::size_t i = 0; i < ps.scales.size(); ++i) d.scale_indices.push_back(i);
    }
    for (std::size_t k = 0; k < d.scale_indices.size(); ++k) {
      listed[d.scale_indices[k]] = k;
      d.scales.push_back(ps.scales[d.scale_indices[k]]);
    }
    d.values.resize(d.scale_indices.size() * d.points * d.dimension);
    std::size_t loaded = 0;
    Statement s = impl_->prepare("descriptors_of_mesh");
    s.bind(1, d.mesh_id).bind(2, ps.id);
    while (s.step()) {
      const std::size_t p = std::size_t(s.integer(0)), si = std::size_t(s.integer(1));
      if (si >= listed.size() || p >= d.points) fail(ErrorCode::corruption, mesh + ": descriptor rows do not match the parameter set");
      if (listed[si] == SIZE_MAX) continue;
      const auto blob = s.blob(2);
      if (blob.size() != d.dimension * sizeof(float)) fail(ErrorCode::corruption, mesh + ": descriptor of the wrong size");
      std::memcpy(d.values.data() + (listed[si] * d.points + p) * d.dimension, blob.data(), blob.size());
      ++loaded;
    }
    if (loaded == 0)
      return Status(ErrorCode::not_found, mesh + ": no descriptors for parameter set " + std::to_string(ps.id) +
                                              " (ingest it with that set's parameters)");
    if (loaded != d.scale_indices.size() * d.points) fail(ErrorCode::corruption, mesh + ": descriptors missing");
    d.fresh = descriptors_fresh(*impl_->db, d.mesh_id, ps.id);
    return d;
  });
}

Result<ScaleDescriptors> Database::scale_descriptors(double scale, std::int64_t parameter_set) {
  return guarded([&]() -> Result<ScaleDescriptors> {
    const detail::ParameterSetInfo ps = detail::resolve_parameter_set(*impl_->db, parameter_set);
    ScaleDescriptors d;
    d.parameter_set_id = ps.id;
    d.scale_index = detail::scale_index(ps, scale);
    d.scale = ps.scales[d.scale_index];
    d.points = ps.points;
    d.dimension = ps.dimension;
    const detail::RankedMeshes meshes = detail::ranked_meshes(*impl_->db, ps.id);
    for (const detail::RankedMesh& m : meshes.meshes) d.mesh_ids.push_back(m.id);
    detail::RegionTable regions = detail::read_regions(*impl_->db, ps, meshes);
    detail::read_scale_descriptors(*impl_->db, ps, d.scale_index, regions, d.values);
    d.region_ids = std::move(regions.ids);
    return d;
  });
}

Result<StoredAnnIndex> Database::stored_ann_index(const ScaleDescriptors& fresh) {
  return guarded([&]() -> Result<StoredAnnIndex> {
    StoredAnnIndex out;
    const std::size_t dim = fresh.dimension, rows = fresh.region_ids.size();
    if (fresh.values.size() != rows * dim)
      return Status(ErrorCode::invalid_argument, "stored_ann_index: descriptors do not match their region ids");
    detail::StoredAnnTree tree;
    if (!detail::read_ann_tree(*impl_->db, fresh.parameter_set_id, fresh.scale_index, dim, "", tree, out.why)) return out;
    if (tree.base != rows || tree.slots.size() != rows) {
      out.why = "points added or removed since the build";
      return out;
    }
    std::unordered_map<std::int64_t, std::size_t> row_of;
    for (std::size_t i = 0; i < rows; ++i) row_of[fresh.region_ids[i]] = i;
    std::vector<float> dataset(rows * dim);
    std::vector<char> seen(rows, 0);
    for (std::size_t k = 0; k < rows; ++k) {
      const auto it = row_of.find(tree.slots[k]);
      if (it == row_of.end() || seen[it->second]) {
        out.why = "the index does not cover the current descriptors";
        return out;
      }
      seen[it->second] = 1;
      std::copy_n(fresh.values.data() + it->second * dim, dim, dataset.data() + k * dim);
    }
    AnnParams parsed;
    const AnnParams* params = AnnParams::parse(tree.params, parsed) ? &parsed : nullptr;
    if (!params) {
      out.why = "built with parameters this build does not read (" + tree.params + ")";
      return out;
    }
    Result<AnnIndex> index = AnnIndex::load(tree.tree, std::move(dataset), dim, *params, rows);
    if (!index.ok()) {
      out.why = "damaged: " + index.status().message();
      return out;
    }
    out.index = std::move(*index);
    out.region_ids = std::move(tree.slots);
    out.usable = true;
    return out;
  });
}

Result<RegionScores> Database::region_scores(const std::string& mesh, const ScoreQuery& query) {
  return guarded([&]() -> Result<RegionScores> {
    const ScoreSource src = score_source(*impl_->db, mesh, query);
    RegionScores r;
    r.run = src.run;
    read_mesh_regions(*impl_->db, mesh, src.mesh, src.ps.id, r.region_ids, r.centres, nullptr);
    r.scores.assign(r.region_ids.size(), std::nullopt);
    Statement s = impl_->prepare("scores_of_mesh");
    read_mesh_scores(s, src, r.scores);
    return r;
  });
}

Result<ScoreRange> Database::score_range(const ScoreQuery& query, double lower, double upper) {
  return guarded([&]() -> Result<ScoreRange> {
    if (!(lower >= 0 && lower <= upper && upper <= 1))
      return Status(ErrorCode::invalid_argument, "score_range: quantiles must satisfy 0 <= lower <= upper <= 1");
    const detail::ParameterSetInfo ps = detail::resolve_parameter_set(*impl_->db, query.parameter_set);
    const std::size_t scale = detail::scale_index(ps, query.scale);
    ScoreRange r;
    r.run = open_run(*impl_->db, ps, query);
    std::vector<double> v;
    Statement s = impl_->prepare("scores_of_run_scale");
    s.bind(1, r.run.run_id).bind(2, std::int64_t(scale));
    while (s.step()) v.push_back(s.real(0));
    if (v.empty())
      return Status(ErrorCode::not_found, "no rankable distinction at scale " + std::to_string(ps.scales[scale]) +
                                              " in run " + std::to_string(r.run.run_id));
    r.count = v.size();
    auto at = [&](double q) {
      const std::size_t k = std::min(v.size() - 1, std::size_t(std::llround(q * double(v.size() - 1))));
      std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(k), v.end());
      return v[k];
    };
    r.lo = at(lower);
    r.hi = at(upper);
    return r;
  });
}

Result<StoredVertexMap> Database::vertex_map(const std::string& mesh, const ScoreQuery& query) {
  return guarded([&]() -> Result<StoredVertexMap> {
    const ScoreSource src = score_source(*impl_->db, mesh, query);
    StoredVertexMap v;
    v.run = src.run;
    Statement s = impl_->prepare("vertex_map_of");
    s.bind(1, v.run.run_id).bind(2, src.mesh).bind(3, std::int64_t(src.scale));
    if (s.step()) {  // stored by a recompute with store_vertex_maps
      const auto blob = s.blob(0);
      if (blob.size() % sizeof(float) != 0) fail(ErrorCode::corruption, mesh + ": vertex map of a bad size");
      v.values.resize(blob.size() / sizeof(float));
      if (!blob.empty()) std::memcpy(v.values.data(), blob.data(), blob.size());
      return v;
    }
    // Computed from the run's scores, as recompute computes the maps it stores (the same
    // function, inputs and sigma: the same bits).
    std::vector<std::int64_t> ids;
    std::vector<Vec3> centres;
    read_mesh_regions(*impl_->db, mesh, src.mesh, src.ps.id, ids, centres, nullptr);
    std::vector<std::optional<double>> stored(ids.size());
    Statement sc = impl_->prepare("scores_of_mesh");
    if (read_mesh_scores(sc, src, stored) == 0)
      return Status(ErrorCode::not_found, mesh + ": run " + std::to_string(v.run.run_id) + " has no scores at scale " +
                                              std::to_string(src.ps.scales[src.scale]) + " (recompute it at that scale)");
    std::vector<double> scores(ids.size());
    for (std::size_t p = 0; p < ids.size(); ++p) scores[p] = stored[p].value_or(std::numeric_limits<double>::quiet_NaN());
    Statement r = impl_->prepare("mesh_record_by_id");  // radius_max: the unit of sigma
    r.bind(1, src.mesh);
    if (!r.step()) fail(ErrorCode::not_found, mesh + ": no such mesh");
    const Mesh geometry = detail::read_geometry(*impl_->db, src.mesh, false);
    Result<std::vector<float>> computed = distinct::vertex_map(geometry, centres, scores, v.run.sigma * r.real(5));
    if (!computed.ok()) return computed.status();
    v.values = std::move(*computed);
    return v;
  });
}

}  // namespace distinct
