// Typed reads and writes of the store's tables (see tables.h); statements in
// sql/statements.sql.
#include "store/tables.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <numeric>

#include "store/schema.h"
#include "util/failure.h"
#include "util/huge_pages.h"
#include "util/text.h"

namespace distinct::detail {
namespace {

Statement named(const Connection& db, const char* name) { return db.prepare(statement(name)); }

std::string json_list(std::span<const std::size_t> values) {
  std::string s = "[";
  for (std::size_t i = 0; i < values.size(); ++i) s += (i ? "," : "") + std::to_string(values[i]);
  return s + "]";
}

}  // namespace

ParameterSetInfo resolve_parameter_set(const Connection& db, std::int64_t requested) {
  ParameterSetInfo ps;
  std::size_t n = 0;
  Statement s = named(db, "parameter_set_ids");
  while (s.step()) {
    ++n;
    if (requested != 0 && s.integer(0) != requested) continue;
    if (requested == 0 && n > 1)
      fail(ErrorCode::invalid_argument, "the database has several parameter sets; choose one (see `distinct status`)");
    ps.id = s.integer(0);
    ps.points = std::size_t(s.integer(1));
    ps.dimension = std::size_t(s.integer(2));
  }
  if (ps.id == 0)
    fail(ErrorCode::not_found, requested == 0 ? "the database has no parameter set (ingest meshes first)"
                                              : "no parameter set " + std::to_string(requested));
  if (ps.dimension == 0 || ps.points == 0) fail(ErrorCode::corruption, "parameter set without points or dimension");
  Statement sc = named(db, "parameter_set_scales");
  sc.bind(1, ps.id);
  while (sc.step()) ps.scales.push_back(sc.real(0));
  if (ps.scales.empty()) fail(ErrorCode::corruption, "parameter set without scales");
  return ps;
}

std::size_t scale_index(const ParameterSetInfo& ps, double scale) {
  for (std::size_t i = 0; i < ps.scales.size(); ++i)
    if (std::fabs(ps.scales[i] - scale) < 1e-9) return i;
  std::string have;
  for (double s : ps.scales) have += (have.empty() ? "" : ", ") + number_text(s);
  fail(ErrorCode::invalid_argument,
       "parameter set " + std::to_string(ps.id) + " has no scale " + number_text(scale) + " (its scales: " + have + ")");
}

ClassificationInfo resolve_classification(const Connection& db, const std::string& name) {
  ClassificationInfo cf;
  std::size_t n = 0;
  Statement s = named(db, "classification_ids");
  while (s.step()) {
    ++n;
    if (!name.empty() && s.text(1) != name) continue;
    if (name.empty() && n > 1) fail(ErrorCode::invalid_argument, "the database has several classifications; choose one with --classification");
    cf = {s.integer(0), s.integer(2), s.text(1)};
  }
  if (cf.id == 0)
    fail(ErrorCode::not_found, name.empty() ? "the database has no classification" : "no classification named '" + name + "'");
  return cf;
}

std::string RankedMeshes::fingerprint() const {
  std::string f;
  for (const RankedMesh& r : meshes) f += (f.empty() ? "" : ",") + std::to_string(r.id) + ":" + r.hash;
  return f;
}

RankedMeshes ranked_meshes(const Connection& db, std::int64_t ps) {
  RankedMeshes r;
  Statement s = named(db, "ranked_meshes");
  s.bind(1, ps);
  while (s.step()) {
    r.position.emplace(s.integer(0), r.meshes.size());
    r.meshes.push_back({s.integer(0), s.text(1), s.real(2)});
  }
  return r;
}

std::vector<std::int64_t> class_ids(const Connection& db, std::int64_t cf, const RankedMeshes& meshes) {
  std::vector<std::int64_t> ids(meshes.size(), -1);
  Statement s = named(db, "memberships_of");
  s.bind(1, cf);
  while (s.step()) {
    const std::size_t l = meshes.find(s.integer(0));
    if (l != SIZE_MAX) ids[l] = s.integer(1);
  }
  return ids;
}

std::vector<int> dense_labels(std::span<const std::int64_t> ids) {
  std::vector<int> labels(ids.size(), -1);
  std::map<std::int64_t, int> dense;
  for (std::size_t l = 0; l < ids.size(); ++l)
    if (ids[l] >= 0) labels[l] = dense.emplace(ids[l], int(dense.size())).first->second;
  return labels;
}

void read_scale_descriptors(const Connection& db, const ParameterSetInfo& ps, std::size_t scale, const RegionTable& regions,
                            std::vector<float>& out) {
  const std::size_t dim = ps.dimension, rows = regions.ids.size();
  // Rows come in region id order, which is (mesh, point) order for meshes ingested in id
  // order, so they are appended without first zero-filling the array; an out-of-order row
  // switches to placing rows at their index.
  out.clear();
  if (out.capacity() < rows * dim) {
    out = {};
    out.reserve(rows * dim);
    advise_huge_pages(out.data(), rows * dim * sizeof(float));  // first touch below: 1/512 of the page faults
  }
  bool in_order = true;
  std::vector<char> seen(rows, 0);
  std::size_t loaded = 0;
  Statement s = named(db, "scale_descriptors");
  s.bind(1, std::int64_t(scale));
  while (s.step()) {
    const auto it = regions.row_of.find(s.integer(0));  // rows of other parameter sets are not among them
    if (it == regions.row_of.end()) continue;
    const std::size_t row = it->second;
    const auto blob = s.blob(1);
    if (blob.size() != dim * sizeof(float)) fail(ErrorCode::corruption, "descriptor rows do not match their parameter set");
    loaded += !seen[row];
    seen[row] = 1;
    const float* v = reinterpret_cast<const float*>(blob.data());
    if (in_order && row * dim == out.size()) {
      out.insert(out.end(), v, v + dim);
      continue;
    }
    if (in_order) {
      out.resize(rows * dim);
      in_order = false;
    }
    std::memcpy(out.data() + row * dim, v, blob.size());
  }
  if (loaded != rows) fail(ErrorCode::corruption, "missing descriptors for a mesh marked fresh");
  out.resize(rows * dim);
}

MeshIdRanges mesh_id_ranges(const RegionTable& regions, std::size_t points) {
  MeshIdRanges r;
  if (points == 0 || regions.ids.size() % points != 0) return r;
  const std::size_t m = regions.ids.size() / points;
  std::vector<std::int64_t> lo(m), hi(m);
  for (std::size_t l = 0; l < m; ++l) {
    const auto [a, b] = std::minmax_element(regions.ids.begin() + std::ptrdiff_t(l * points),
                                            regions.ids.begin() + std::ptrdiff_t((l + 1) * points));
    lo[l] = *a;
    hi[l] = *b;
  }
  std::vector<std::size_t> order(m);
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return lo[a] < lo[b]; });
  for (std::size_t i = 1; i < m; ++i)
    if (lo[order[i]] <= hi[order[i - 1]]) return r;  // interleaved: read a scale whole
  r.order = std::move(order);
  for (std::size_t l : r.order) {
    r.first.push_back(lo[l]);
    r.last.push_back(hi[l]);
  }
  return r;
}

void stream_scale_descriptors(const Connection& db, const ParameterSetInfo& ps, std::size_t scale, const RegionTable& regions,
                              const MeshIdRanges& ranges, std::size_t begin, std::size_t end, std::size_t block_rows,
                              std::vector<float>& buffer,
                              const std::function<void(std::size_t first, std::size_t last, std::span<const float> rows)>& block) {
  if (begin >= end) return;
  if (end > ranges.order.size()) fail(ErrorCode::internal, "descriptor stream past its meshes");
  const std::size_t dim = ps.dimension, points = ps.points;
  const std::size_t per_block = std::max<std::size_t>(1, block_rows / points);  // meshes per block
  if (buffer.size() < per_block * points * dim) buffer.resize(per_block * points * dim);
  std::vector<std::uint32_t> have(end - begin, 0);  // rows seen per mesh
  std::size_t first = begin, cur = begin;             // the block's first mesh, the mesh being read
  auto flush = [&](std::size_t last) {
    for (std::size_t i = first; i < last; ++i)
      if (have[i - begin] != points) fail(ErrorCode::corruption, "missing descriptors for a mesh marked fresh");
    if (last > first) block(first, last, std::span<const float>(buffer).first((last - first) * points * dim));
    first = last;
  };
  Statement s = named(db, "scale_descriptors_between");
  s.bind(1, std::int64_t(scale)).bind(2, ranges.first[begin]).bind(3, ranges.last[end - 1]);
  while (s.step()) {
    const std::int64_t id = s.integer(0);
    const auto it = regions.row_of.find(id);  // rows of other parameter sets are not among them
    if (it == regions.row_of.end()) continue;
    while (cur < end && id > ranges.last[cur]) ++cur;  // ids ascend: past this mesh's range
    if (cur == end || id < ranges.first[cur] || ranges.order[cur] != it->second / points)
      fail(ErrorCode::internal, "descriptor rows outside their meshes' id ranges");
    if (cur - first >= per_block) flush(cur);
    const auto v = s.blob(1);
    if (v.size() != dim * sizeof(float)) fail(ErrorCode::corruption, "descriptor rows do not match their parameter set");
    const std::size_t p = it->second % points;
    std::memcpy(buffer.data() + ((cur - first) * points + p) * dim, v.data(), v.size());
    ++have[cur - begin];
  }
  flush(end);
}

RegionTable read_regions(const Connection& db, const ParameterSetInfo& ps, const RankedMeshes& meshes) {
  RegionTable t;
  const std::size_t rows = meshes.size() * ps.points;
  t.ids.assign(rows, 0);
  t.centres.resize(rows);
  t.normals.resize(rows);
  Statement s = named(db, "regions_of_set");
  s.bind(1, ps.id);
  while (s.step()) {
    const std::size_t l = meshes.find(s.integer(1));
    const std::size_t p = std::size_t(s.integer(2));
    if (l == SIZE_MAX) continue;
    if (p >= ps.points) fail(ErrorCode::corruption, "region point index beyond its parameter set");
    const std::size_t row = l * ps.points + p;
    t.ids[row] = s.integer(0);
    t.row_of[t.ids[row]] = row;
    t.centres[row] = {float(s.real(3)), float(s.real(4)), float(s.real(5))};
    t.normals[row] = {float(s.real(6)), float(s.real(7)), float(s.real(8))};
  }
  for (std::int64_t id : t.ids)
    if (id == 0) fail(ErrorCode::corruption, "missing regions for a mesh marked fresh");
  return t;
}

Mesh read_geometry(const Connection& db, std::int64_t mesh_id, bool with_triangles) {
  Statement s = named(db, "mesh_geometry");
  s.bind(1, mesh_id).bind(2, std::int64_t(with_triangles));
  if (!s.step()) fail(ErrorCode::not_found, "no mesh with id " + std::to_string(mesh_id));
  Mesh m;
  const auto v = s.blob(0);
  if (v.size() % sizeof(Vec3) != 0) fail(ErrorCode::corruption, "mesh " + std::to_string(mesh_id) + ": vertex blob of a bad size");
  m.vertices.resize(v.size() / sizeof(Vec3));
  if (!v.empty()) std::memcpy(m.vertices.data(), v.data(), v.size());
  if (with_triangles) {
    const auto t = s.blob(1);
    if (t.size() % sizeof(Triangle) != 0) fail(ErrorCode::corruption, "mesh " + std::to_string(mesh_id) + ": triangle blob of a bad size");
    m.triangles.resize(t.size() / sizeof(Triangle));
    if (!t.empty()) std::memcpy(m.triangles.data(), t.data(), t.size());
    // Everything downstream indexes vertices by these: a damaged or crafted file must not.
    for (const Triangle& tri : m.triangles)
      for (std::uint32_t i : tri)
        if (i >= m.vertices.size())
          fail(ErrorCode::corruption, "mesh " + std::to_string(mesh_id) + ": a triangle refers to vertex " +
                                          std::to_string(i) + " of " + std::to_string(m.vertices.size()));
  }
  return m;
}

namespace {
std::string_view profile_hash(const RankedMesh& m) { return detail::profile_hash(m.hash); }
}  // namespace

void read_profiles(const Connection& db, const ParameterSetInfo& ps, std::size_t scale, const RankedMeshes& meshes,
                   std::vector<float>& out, std::vector<char>& fresh) {
  const std::size_t m = meshes.size(), points = ps.points;
  out.assign(m * points * m, 0.0f);
  fresh.assign(m * m, 0);
  Statement s = named(db, "profiles_of_scale");
  s.bind(1, ps.id).bind(2, std::int64_t(scale));
  while (s.step()) {
    const std::size_t a = meshes.find(s.integer(0)), b = meshes.find(s.integer(1));
    if (a == SIZE_MAX || b == SIZE_MAX) continue;
    if (s.text(3) == profile_hash(meshes.meshes[a]) && s.text(4) == profile_hash(meshes.meshes[b])) fresh[a * m + b] = 1;
    const auto blob = s.blob(2);
    if (blob.size() != points * sizeof(float)) fail(ErrorCode::corruption, "profile of the wrong size");
    const float* v = reinterpret_cast<const float*>(blob.data());
    for (std::size_t p = 0; p < points; ++p) out[(a * points + p) * m + b] = v[p];
  }
}

bool read_profile_rows(const Connection& db, const ParameterSetInfo& ps, std::size_t scale, const RankedMeshes& meshes,
                       std::span<const std::size_t> rows, std::vector<float>& out) {
  const std::size_t m = meshes.size(), points = ps.points;
  out.assign(rows.size() * points * m, 0.0f);
  Statement s = named(db, "profiles_of_mesh");
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const std::size_t a = rows[k];
    std::size_t fresh = 0;
    s.reset();
    s.bind(1, ps.id).bind(2, std::int64_t(scale)).bind(3, meshes.meshes[a].id);
    while (s.step()) {
      const std::size_t b = meshes.find(s.integer(0));
      if (b == SIZE_MAX || b == a) continue;
      if (s.text(2) != profile_hash(meshes.meshes[a]) || s.text(3) != profile_hash(meshes.meshes[b])) return false;
      const auto blob = s.blob(1);
      if (blob.size() != points * sizeof(float)) fail(ErrorCode::corruption, "profile of the wrong size");
      const float* v = reinterpret_cast<const float*>(blob.data());
      for (std::size_t p = 0; p < points; ++p) out[(k * points + p) * m + b] = v[p];
      ++fresh;
    }
    if (fresh != m - 1) return false;
  }
  return true;
}

ProfileWriter::ProfileWriter(const Connection& db, std::int64_t ps, std::size_t scale, const RankedMeshes& meshes)
    : insert_(named(db, "put_profile")), delete_(named(db, "delete_profile")), delete_mesh_(named(db, "delete_mesh_profiles")),
      ps_(ps), scale_(scale), meshes_(meshes) {}

void ProfileWriter::put(std::size_t a, std::size_t b, const float* rows, std::size_t stride, std::size_t points) {
  column_.resize(points);
  for (std::size_t p = 0; p < points; ++p) column_[p] = rows[p * stride];
  delete_.reset();
  delete_.bind(1, ps_).bind(2, std::int64_t(scale_)).bind(3, meshes_.meshes[a].id).bind(4, meshes_.meshes[b].id).run();
  insert(a, b, column_.data(), points);
}

void ProfileWriter::put_mesh(std::size_t a, const float* block, std::size_t points) {
  const std::size_t m = meshes_.size();
  rows_.resize(m * points);
  for (std::size_t p = 0; p < points; ++p)
    for (std::size_t b = 0; b < m; ++b) rows_[b * points + p] = block[p * m + b];
  delete_mesh_.reset();
  delete_mesh_.bind(1, ps_).bind(2, std::int64_t(scale_)).bind(3, meshes_.meshes[a].id).run();
  for (std::size_t b = 0; b < m; ++b)
    if (b != a) insert(a, b, rows_.data() + b * points, points);
}

void ProfileWriter::insert(std::size_t a, std::size_t b, const float* distances, std::size_t points) {
  insert_.reset();
  insert_.bind(1, ps_).bind(2, std::int64_t(scale_)).bind(3, meshes_.meshes[a].id).bind(4, meshes_.meshes[b].id)
      .bind(5, profile_hash(meshes_.meshes[a])).bind(6, profile_hash(meshes_.meshes[b]))
      .bind_blob(7, distances, points * sizeof(float)).run();
  ++written_;
}

std::optional<StoredRun> find_run(const Connection& db, const RunKey& key) {
  Statement s = named(db, "find_run");
  s.bind(1, key.parameter_set).bind(2, key.classification).bind(3, key.measure).bind(4, key.method).bind(5, key.neighbors);
  if (!s.step()) return std::nullopt;
  StoredRun run{s.integer(0), {s.integer(1), s.text(2), s.real(3), {}}};
  const auto labels = s.blob(6);
  if (!labels.empty() && labels.size() % sizeof(std::int64_t) == 0) {
    run.inputs.labels.resize(labels.size() / sizeof(std::int64_t));
    std::memcpy(run.inputs.labels.data(), labels.data(), labels.size());
  }
  return run;
}

std::vector<RunRow> runs_for(const Connection& db, std::int64_t parameter_set, std::int64_t classification,
                             const std::string& measure, const std::string& method) {
  std::vector<RunRow> out;
  Statement s = named(db, "runs_of");
  s.bind(1, parameter_set).bind(2, classification).bind(3, measure);
  while (s.step()) {
    const std::string m = s.text(3);
    if (!method.empty() && m != method && !(method == "approx" && m.rfind("approx", 0) == 0)) continue;
    out.push_back({s.integer(0), s.text(1), s.text(2), m, s.text(5), s.text(6), s.integer(4), s.real(7)});
  }
  // Fresh first, keeping newest first within each group. (Sorting here rather than in SQL:
  // an ORDER BY on the view's state would evaluate its fingerprint check once more per run.)
  std::stable_partition(out.begin(), out.end(), [](const RunRow& r) { return r.state == "fresh"; });
  return out;
}

std::int64_t upsert_run(const Connection& db, const RunKey& key, const RunInputs& in, std::optional<std::int64_t> existing) {
  const std::size_t label_bytes = in.labels.size() * sizeof(std::int64_t);
  if (existing) {
    named(db, "update_run").bind(4, in.classification_version).bind(5, in.fingerprint).bind(6, in.sigma).bind(9, *existing)
        .bind_blob(10, in.labels.data(), label_bytes).run();
    return *existing;
  }
  named(db, "insert_run").bind(1, key.parameter_set).bind(2, key.classification).bind(3, key.measure)
      .bind(4, in.classification_version).bind(5, in.fingerprint).bind(6, in.sigma).bind(7, key.method).bind(8, key.neighbors)
      .bind_blob(10, in.labels.data(), label_bytes).run();
  return db.last_insert_rowid();
}

void set_run_labels(const Connection& db, std::int64_t run, std::span<const std::int64_t> labels) {
  named(db, "set_run_labels").bind(1, run).bind_blob(2, labels.data(), labels.size() * sizeof(std::int64_t)).run();
}

bool profiles_exist(const Connection& db, std::int64_t parameter_set, std::size_t scale) {
  Statement n = named(db, "profiles_exist");
  n.bind(1, parameter_set).bind(2, std::int64_t(scale));
  n.step();
  return n.integer(0) != 0;
}

std::size_t run_score_count(const Connection& db, std::int64_t run) {
  Statement n = named(db, "run_score_count");
  n.bind(1, run);
  n.step();
  return std::size_t(n.integer(0));
}

void drop_run_scales(const Connection& db, std::int64_t run, std::span<const std::size_t> kept, bool keep_maps) {
  const std::string list = json_list(kept);
  named(db, "drop_run_scale_scores").bind(1, run).bind(2, list).run();
  named(db, "drop_run_scale_maps").bind(1, run).bind(2, list).bind(3, std::int64_t(keep_maps)).run();
}

std::vector<std::vector<double>> read_run_scores(const Connection& db, std::int64_t run, std::size_t scales,
                                                 std::span<const std::size_t> computed, const RegionTable& regions,
                                                 const RankedMeshes& meshes) {
  std::vector<std::vector<double>> old(scales);
  for (std::size_t scale : computed) old[scale].assign(regions.ids.size(), kAbsent);
  std::vector<std::pair<std::int64_t, std::int64_t>> gone;
  {
    Statement s = named(db, "run_scores");
    s.bind(1, run);
    while (s.step()) {
      auto it = regions.row_of.find(s.integer(0));
      const std::size_t scale = std::size_t(s.integer(1));
      if (it == regions.row_of.end() || scale >= scales) {
        gone.emplace_back(s.integer(0), s.integer(1));
        continue;
      }
      if (old[scale].empty()) continue;
      old[scale][it->second] = s.type(2) == SQLITE_NULL ? std::numeric_limits<double>::quiet_NaN() : s.real(2);
    }
  }
  Statement del = named(db, "delete_run_score");
  for (const auto& [region, scale] : gone) {
    del.reset();
    del.bind(1, run).bind(2, region).bind(3, scale).run();
  }
  std::vector<std::int64_t> unranked;
  {
    Statement v = named(db, "run_map_meshes");
    v.bind(1, run);
    while (v.step())
      if (meshes.find(v.integer(0)) == SIZE_MAX) unranked.push_back(v.integer(0));
  }
  std::sort(unranked.begin(), unranked.end());
  unranked.erase(std::unique(unranked.begin(), unranked.end()), unranked.end());
  Statement vdel = named(db, "delete_run_maps_of_mesh");
  for (std::int64_t id : unranked) {
    vdel.reset();
    vdel.bind(1, run).bind(2, id).run();
  }
  return old;
}

ScoreWriter::ScoreWriter(const Connection& db, std::int64_t run)
    : insert_(named(db, "insert_score")), update_(named(db, "update_score")), run_(run) {}

void ScoreWriter::put(std::int64_t region, std::size_t scale, double value, bool existed) {
  Statement& st = existed ? update_ : insert_;
  st.reset();
  st.bind(1, run_).bind(2, region).bind(3, std::int64_t(scale));
  if (std::isnan(value)) st.bind_null(4);
  else st.bind(4, value);
  st.run();
}

RunRanks read_run_ranks(const Connection& db, std::int64_t run, std::size_t scales) {
  RunRanks out;
  Statement s = named(db, "run_ranks_of");
  s.bind(1, run);
  while (s.step()) {
    const auto keys = s.blob(1), ranks = s.blob(2);
    // Blobs that do not fit each other or the scales are left out: that mesh is ranked from
    // its rows.
    const std::size_t n = keys.size() / 4, width = n == 0 ? 0 : ranks.size() / n;
    if (scales == 0 || keys.size() % 4 != 0 || n % scales != 0 || ranks.size() != n * width || (n > 0 && width != 2 && width != 4))
      continue;
    StoredRanks& r = out[s.integer(0)];
    r.keys.assign(keys.begin(), keys.end());
    r.places.assign(ranks.begin(), ranks.end());
    r.each = n / scales;
    r.width = width;
  }
  return out;
}

void StoredRanks::entries(std::size_t scale, std::size_t first, std::size_t n, std::vector<RelevantRank>& out) const {
  if (first + n > each) fail(ErrorCode::internal, "class-mate ranks read past their scale");
  out.resize(n);
  const std::size_t at = scale * each + first;
  for (std::size_t i = 0; i < n; ++i) std::memcpy(&out[i].key, keys.data() + 4 * (at + i), 4);
  if (width == 2) {
    for (std::size_t i = 0; i < n; ++i) {
      std::uint16_t r;
      std::memcpy(&r, places.data() + 2 * (at + i), 2);
      out[i].rank = r;
    }
  } else {
    for (std::size_t i = 0; i < n; ++i) std::memcpy(&out[i].rank, places.data() + 4 * (at + i), 4);
  }
}

void write_run_ranks(const Connection& db, std::int64_t run, std::int64_t mesh,
                     std::span<const std::vector<RelevantRank>* const> scales, bool keys) {
  static const char none = 0;  // (a null pointer would bind NULL: a mesh alone in its class has no mates)
  std::size_t n = 0;
  std::uint32_t most = 0;
  for (const std::vector<RelevantRank>* e : scales) {
    n += e->size();
    for (const RelevantRank& r : *e) most = std::max(most, r.rank);
  }
  const std::size_t width = most < 65536 ? 2 : 4;
  std::vector<unsigned char> bytes(n * 4);
  auto put = [&](const char* statement, std::size_t size) {
    named(db, statement).bind(1, run).bind(2, mesh).bind_blob(3, size == 0 ? static_cast<const void*>(&none) : bytes.data(), size).run();
  };
  if (keys) {
    std::size_t i = 0;
    for (const std::vector<RelevantRank>* e : scales)
      for (const RelevantRank& r : *e) std::memcpy(bytes.data() + 4 * i++, &r.key, 4);
    put("put_run_mate_keys", 4 * n);
  }
  std::size_t i = 0;
  for (const std::vector<RelevantRank>* e : scales)
    for (const RelevantRank& r : *e) {
      if (width == 2) {
        const std::uint16_t v = std::uint16_t(r.rank);
        std::memcpy(bytes.data() + 2 * i, &v, 2);
      } else {
        std::memcpy(bytes.data() + 4 * i, &r.rank, 4);
      }
      ++i;
    }
  put("put_run_ranks", width * n);
}

void delete_run_ranks(const Connection& db, std::int64_t run) {
  named(db, "delete_run_ranks").bind(1, run).run();
  named(db, "delete_run_mate_keys").bind(1, run).run();
}

std::vector<std::pair<std::int64_t, std::string>> removed_meshes(const Connection& db) {
  std::vector<std::pair<std::int64_t, std::string>> out;
  Statement s = named(db, "removed_meshes");
  while (s.step()) out.emplace_back(s.integer(0), s.text(1));
  return out;
}

bool read_profile_column(const Connection& db, const ParameterSetInfo& ps, std::size_t scale, const RankedMeshes& meshes,
                         std::int64_t removed, const std::string& removed_hash, std::span<const char> need,
                         std::vector<float>& out) {
  const std::size_t m = meshes.size(), points = ps.points;
  out.assign(m * points, 0.0f);
  std::vector<char> have(m, 0);
  const std::string_view hash = std::string_view(removed_hash).substr(0, kProfileHashDigits);
  Statement s = named(db, "profiles_to_mesh");
  s.bind(1, ps.id).bind(2, std::int64_t(scale)).bind(3, removed);
  while (s.step()) {
    const std::size_t b = meshes.find(s.integer(0));
    if (b == SIZE_MAX || s.text(1) != profile_hash(meshes.meshes[b]) || s.text(2) != hash) continue;
    const auto blob = s.blob(3);
    if (blob.size() != points * sizeof(float)) fail(ErrorCode::corruption, "profile of the wrong size");
    std::memcpy(out.data() + b * points, blob.data(), blob.size());
    have[b] = 1;
  }
  for (std::size_t b = 0; b < m; ++b)
    if (!have[b] && (need.empty() || need[b])) return false;
  return true;
}

void forget_removed_mesh(const Connection& db, std::int64_t removed, const std::string& removed_hash) {
  named(db, "forget_removed_profiles").bind(1, removed).bind(2, removed_hash).run();
  named(db, "forget_removed_mesh").bind(1, removed).run();
}

std::vector<std::size_t> vertex_map_counts(const Connection& db, std::int64_t run, const RankedMeshes& meshes) {
  std::vector<std::size_t> have(meshes.size(), 0);
  Statement v = named(db, "run_map_meshes");
  v.bind(1, run);
  while (v.step()) {
    const std::size_t l = meshes.find(v.integer(0));
    if (l != SIZE_MAX) ++have[l];
  }
  return have;
}

void write_vertex_map(const Connection& db, std::int64_t run, std::int64_t mesh, std::size_t scale, std::span<const float> values) {
  named(db, "delete_vertex_map").bind(1, run).bind(2, mesh).bind(3, std::int64_t(scale)).run();
  named(db, "put_vertex_map").bind(1, run).bind(2, mesh).bind(3, std::int64_t(scale))
      .bind_blob(4, values.data(), values.size() * sizeof(float)).run();
}

}  // namespace distinct::detail
