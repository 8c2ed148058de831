// similar_regions(region, k [, scale, include_own, exact]) (docs/sql-functions.md): the fresh
// descriptors of one parameter set and scale nearest to a region's by L2 distance (the paper's
// descriptor distance, Sec. 3.3), from the stored FLANN index (Muja & Lowe 2014) when it covers
// exactly the scale's fresh descriptors (Database::stored_ann_index), else exactly (a
// matrix-vector product over the scale's descriptors kept in memory); the distances reported
// are measured in double.
#include <cblas.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "distinct/sql_functions.h"
#include "sqlfn/vtab.h"
#include "util/text.h"

namespace distinct::detail {
namespace {

int similar_connect(sqlite3* db, void* aux, int, const char* const*, sqlite3_vtab** out, char**) {
  return connect_table(db, aux, out,
                       "CREATE TABLE x(rank INTEGER, region_id INTEGER, mesh TEXT, point_index INTEGER, distance REAL,"
                       " method TEXT, region HIDDEN, k HIDDEN, scale HIDDEN, include_own HIDDEN, exact HIDDEN)");
}

int similar_best_index(sqlite3_vtab*, sqlite3_index_info* info) { return best_index(info, 6, 5, 2); }

std::string fail_similar(Table* t, const std::string& why) {
  set_error(&t->base, "similar_regions: " + why);
  return why;
}

int similar_filter(sqlite3_vtab_cursor* cursor, int mask, const char*, int argc, sqlite3_value** argv) {
  auto* k = reinterpret_cast<Cursor*>(cursor);
  auto* t = reinterpret_cast<Table*>(cursor->pVtab);
  k->rows.clear();
  k->at = 0;
  const std::vector<sqlite3_value*> a = arguments(mask, 5, argc, argv);
  if (!a[0] || !a[1]) {
    fail_similar(t, std::string("the ") + (!a[0] ? "region" : "k") +
                        " argument is missing: similar_regions(REGION, K[, SCALE, INCLUDE_OWN, EXACT]), or WHERE region = "
                        "... AND k = ...");
    return SQLITE_ERROR;
  }
  std::string why;
  std::int64_t region = 0, count = 0, include_own = 0, force_exact = 0;
  if (!integer_arg(a[0], "region (a region id)", region, why) || !integer_arg(a[1], "k", count, why) ||
      !flag_arg(a[3], "include_own", include_own, why) || !flag_arg(a[4], "exact", force_exact, why)) {
    fail_similar(t, why);
    return SQLITE_ERROR;
  }
  if (count < 1 || count > kMaxSimilarRegions) {
    fail_similar(t, "k must be 1 to " + std::to_string(kMaxSimilarRegions) + ", not " + std::to_string(count));
    return SQLITE_ERROR;
  }
  if (a[2] && sqlite3_value_type(a[2]) != SQLITE_INTEGER && sqlite3_value_type(a[2]) != SQLITE_FLOAT) {
    fail_similar(t, "scale must be a number (one of the parameter set's scales)");
    return SQLITE_ERROR;
  }
  Context& c = *t->context;
  Database* db = database(c, why);
  if (!db) {
    fail_similar(t, why);
    return SQLITE_ERROR;
  }
  // The region: its mesh and parameter set, and that set's scales.
  Result<QueryResult> r = db->query("SELECT r.parameter_set_id, r.mesh_id, r.point_index, m.name FROM regions r "
                                    "JOIN meshes m ON m.id = r.mesh_id WHERE r.id = ?", {}, {region});
  if (!r.ok() || r->rows.empty()) {
    fail_similar(t, r.ok() ? "no region with id " + std::to_string(region) : r.status().message());
    return SQLITE_ERROR;
  }
  const std::int64_t ps = r->rows[0][0].integer, own_mesh = r->rows[0][1].integer;
  const std::string own_name = r->rows[0][3].text;
  if (!c.set_scales.count(ps)) {
    Result<StoredRegions> regions = db->regions(own_name, ps);
    if (!regions.ok()) {
      fail_similar(t, regions.status().message());
      return SQLITE_ERROR;
    }
    c.set_scales[ps] = regions->scales;
  }
  const std::vector<double>& scales = c.set_scales[ps];
  double scale = scales.empty() ? 0 : *std::min_element(scales.begin(), scales.end());
  if (a[2]) scale = sqlite3_value_double(a[2]);
  const auto at_scale = std::find(scales.begin(), scales.end(), scale);
  if (at_scale == scales.end()) {
    std::string list;
    for (double s : scales) list += (list.empty() ? "" : ", ") + detail::number_text(s);
    fail_similar(t, "scale " + detail::number_text(scale) + " is not one of parameter set " + std::to_string(ps) + "'s (" +
                        list + ")");
    return SQLITE_ERROR;
  }
  auto key = std::make_pair(ps, scale);
  auto it = c.scales.find(key);
  if (it == c.scales.end()) {
    Result<ScaleDescriptors> sd = db->scale_descriptors(scale, ps);
    if (!sd.ok()) {
      fail_similar(t, sd.status().message());
      return SQLITE_ERROR;
    }
    ScaleCache cache;
    cache.sd = std::move(*sd);
    const std::size_t rows = cache.sd.region_ids.size(), dim = cache.sd.dimension;
    cache.norms.resize(rows);
    for (std::size_t i = 0; i < rows; ++i) {
      const float* x = cache.sd.values.data() + i * dim;
      cache.norms[i] = cblas_sdot(int(dim), x, 1, x, 1);
      cache.row_of[cache.sd.region_ids[i]] = i;
    }
    Result<StoredAnnIndex> ann = db->stored_ann_index(cache.sd);
    if (ann.ok()) cache.ann = std::move(*ann);  // a failed read: an exact scan, as for no index
    it = c.scales.emplace(key, std::move(cache)).first;
    if (c.mesh_names.empty()) {
      Result<QueryResult> names = db->query("SELECT id, name FROM meshes");
      if (names.ok())
        for (const auto& row : names->rows) c.mesh_names[row[0].integer] = row[1].text;
    }
  }
  const ScaleCache& sc = it->second;
  const auto own_row = sc.row_of.find(region);
  if (own_row == sc.row_of.end()) {
    fail_similar(t, "region " + std::to_string(region) + " of mesh '" + own_name +
                        "' has no fresh descriptor (its mesh changed since it was described: ingest it again)");
    return SQLITE_ERROR;
  }
  const std::size_t rows = sc.sd.region_ids.size(), dim = sc.sd.dimension, points = sc.sd.points;
  const float* q = sc.sd.values.data() + own_row->second * dim;
  auto exact_distance = [&](std::size_t row) {
    const float* x = sc.sd.values.data() + row * dim;
    double s = 0;
    for (std::size_t d = 0; d < dim; ++d) {
      const double e = double(q[d]) - double(x[d]);
      s += e * e;
    }
    return std::sqrt(s);
  };
  auto own_mesh_row = [&](std::size_t row) {
    const std::size_t mesh_index = points ? row / points : 0;
    return mesh_index < sc.sd.mesh_ids.size() && sc.sd.mesh_ids[mesh_index] == own_mesh;
  };
  auto emit = [&](const std::vector<std::pair<double, std::size_t>>& ranked, const char* method) {
    for (std::size_t j = 0; j < ranked.size() && j < std::size_t(count); ++j) {
      const std::size_t i = ranked[j].second, mesh_index = points ? i / points : 0;
      Row row;
      const std::int64_t mesh_id = mesh_index < sc.sd.mesh_ids.size() ? sc.sd.mesh_ids[mesh_index] : 0;
      row.ints = {std::int64_t(j + 1), sc.sd.region_ids[i], std::int64_t(points ? i % points : 0)};
      row.texts = {c.mesh_names.count(mesh_id) ? c.mesh_names[mesh_id] : std::to_string(mesh_id), method};
      row.real = ranked[j].first;
      k->rows.push_back(std::move(row));
    }
  };
  auto by_distance = [&](const auto& x, const auto& y) {
    return x.first < y.first || (x.first == y.first && sc.sd.region_ids[x.second] < sc.sd.region_ids[y.second]);
  };
  if (sc.ann.usable && !force_exact) {
    // The index's nearest points, enough of them that `count` remain once the own mesh's
    // (at most `points`) are left out; their distances measured exactly.
    const std::size_t want = std::min(sc.ann.index.live(), std::size_t(count) + (include_own ? 0 : points));
    std::vector<std::size_t> ids(want);
    std::vector<float> dists(want);
    const int checks = sc.ann.index.params().default_checks();  // recompute's default: 1024 leaves, or 16 lists
    if (const Status st = sc.ann.index.knn(std::span<const float>(q, dim), want, checks, ids, dists, 1); !st.ok()) {
      fail_similar(t, st.message());
      return SQLITE_ERROR;
    }
    std::vector<std::pair<double, std::size_t>> ranked;
    for (std::size_t id : ids) {
      if (id >= sc.ann.region_ids.size()) continue;
      const auto found = sc.row_of.find(sc.ann.region_ids[id]);
      if (found == sc.row_of.end() || (!include_own && own_mesh_row(found->second))) continue;
      ranked.emplace_back(exact_distance(found->second), found->second);
    }
    std::sort(ranked.begin(), ranked.end(), by_distance);
    emit(ranked, "index");
    return SQLITE_OK;
  }
  std::vector<float> dots(rows);
  cblas_sgemv(CblasRowMajor, CblasNoTrans, int(rows), int(dim), 1.0f, sc.sd.values.data(), int(dim), q, 1, 0.0f,
              dots.data(), 1);
  const float qn = sc.norms[own_row->second];
  std::vector<std::pair<float, std::size_t>> candidates;
  candidates.reserve(rows);
  for (std::size_t i = 0; i < rows; ++i) {
    if (!include_own && own_mesh_row(i)) continue;
    candidates.emplace_back(std::max(0.0f, sc.norms[i] + qn - 2 * dots[i]), i);
  }
  // The closest by the fast expansion, then re-measured exactly (so near ties order as the
  // exhaustive distances do): 16 more than asked for absorb the expansion's rounding.
  const std::size_t take = std::min(candidates.size(), std::size_t(count) + 16);
  std::partial_sort(candidates.begin(), candidates.begin() + std::ptrdiff_t(take), candidates.end());
  std::vector<std::pair<double, std::size_t>> exact;
  for (std::size_t j = 0; j < take; ++j) exact.emplace_back(exact_distance(candidates[j].second), candidates[j].second);
  std::sort(exact.begin(), exact.end(), by_distance);
  emit(exact, "exact");
  return SQLITE_OK;
}

int similar_column(sqlite3_vtab_cursor* cursor, sqlite3_context* ctx, int column) {
  const Row& r = reinterpret_cast<Cursor*>(cursor)->rows[reinterpret_cast<Cursor*>(cursor)->at];
  switch (column) {
    case 0: sqlite3_result_int64(ctx, r.ints[0]); break;
    case 1: sqlite3_result_int64(ctx, r.ints[1]); break;
    case 2: sqlite3_result_text(ctx, r.texts[0].c_str(), -1, SQLITE_TRANSIENT); break;
    case 3: sqlite3_result_int64(ctx, r.ints[2]); break;
    case 4: sqlite3_result_double(ctx, r.real); break;
    case 5: sqlite3_result_text(ctx, r.texts[1].c_str(), -1, SQLITE_TRANSIENT); break;
    default: sqlite3_result_null(ctx); break;
  }
  return SQLITE_OK;
}

}  // namespace

const sqlite3_module kSimilarRegions = make_module(similar_connect, similar_best_index, similar_filter, similar_column);

}  // namespace distinct::detail
