// Typed reads and writes of table profiles (see tables.h; migrations/0003, sql/statements.sql):
// the distance profiles of paper Sec. 3.3, per pair of meshes and scale, fresh while both
// meshes' content hashes match.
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

bool profiles_exist(const Connection& db, std::int64_t parameter_set, std::size_t scale) {
  Statement n = named(db, "profiles_exist");
  n.bind(1, parameter_set).bind(2, std::int64_t(scale));
  n.step();
  return n.integer(0) != 0;
}

void drop_scale_profiles(const Connection& db, std::int64_t parameter_set, std::size_t scale) {
  named(db, "drop_scale_profiles").bind(1, parameter_set).bind(2, std::int64_t(scale)).run();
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

}  // namespace distinct::detail
