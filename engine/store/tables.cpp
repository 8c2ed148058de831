// Typed reads of the store's inputs (see tables.h; statements in sql/statements.sql): the
// parameter set, classification, ranked meshes and labels, regions, descriptors and geometry.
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

}  // namespace distinct::detail
