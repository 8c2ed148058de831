// SQL functions over the store (distinct/sql_functions.h; docs/sql-functions.md). The scalar
// functions work on the blobs they are given. The table-valued ones (SQLite eponymous virtual
// tables) answer from the database file of the connection they run on, through a read-only
// Database of this library opened on that file once per connection: similar_regions ranks the
// fresh descriptors of one parameter set and scale by L2 distance to a region's (the paper's
// descriptor distance, Sec. 3.3), from the stored FLANN index (Muja & Lowe 2014) when it
// covers exactly the scale's fresh descriptors, else exactly (a matrix-vector product over the
// scale's descriptors kept in memory), the distances reported measured in double; retrieve is
// `distinct query` (paper Sec. 5) through a prepared retrieval kept per setting. Caches are
// dropped whenever the file changed since they were filled (PRAGMA data_version).
#include "distinct/sql_functions.h"

#include <cblas.h>
#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <memory>
#include <string>
#include <unordered_map>
#include <vector>

#include "distinct/ann.h"
#include "distinct/evaluation.h"
#include "distinct/store.h"
#include "store/schema.h"
#include "store/sqlite.h"
#include "util/failure.h"
#include "util/sha256.h"
#include "util/text.h"

namespace distinct {
namespace {

// ---- scalar functions ----

bool descriptor_arg(sqlite3_context* ctx, sqlite3_value* v, const char* fn, const float** data, int* count) {
  if (sqlite3_value_type(v) != SQLITE_BLOB) {
    sqlite3_result_error(ctx, (std::string(fn) + ": a descriptor must be a blob of float32 values").c_str(), -1);
    return false;
  }
  const int bytes = sqlite3_value_bytes(v);
  if (bytes <= 0 || bytes % 4 != 0) {
    sqlite3_result_error(ctx, (std::string(fn) + ": a descriptor blob of " + std::to_string(bytes) +
                               " bytes is not a whole number of float32 values").c_str(), -1);
    return false;
  }
  *data = static_cast<const float*>(sqlite3_value_blob(v));
  *count = bytes / 4;
  return true;
}

// Reads a float32 that may be unaligned in the blob.
float at(const float* p, int i) {
  float f;
  std::memcpy(&f, reinterpret_cast<const unsigned char*>(p) + std::size_t(i) * 4, 4);
  return f;
}

void hsd_distance(sqlite3_context* ctx, int, sqlite3_value** argv) {
  if (sqlite3_value_type(argv[0]) == SQLITE_NULL || sqlite3_value_type(argv[1]) == SQLITE_NULL) {
    sqlite3_result_null(ctx);
    return;
  }
  const float *a = nullptr, *b = nullptr;
  int na = 0, nb = 0;
  if (!descriptor_arg(ctx, argv[0], "hsd_distance", &a, &na) || !descriptor_arg(ctx, argv[1], "hsd_distance", &b, &nb))
    return;
  if (na != nb) {
    sqlite3_result_error(ctx, ("hsd_distance: descriptors of different lengths (" + std::to_string(na) + " and " +
                               std::to_string(nb) + " values)").c_str(), -1);
    return;
  }
  double s = 0;
  for (int i = 0; i < na; ++i) {
    const double d = double(at(a, i)) - double(at(b, i));
    s += d * d;
  }
  // SQLite stores a NaN result as NULL, the answer for a NULL argument: say it instead.
  if (!std::isfinite(s)) {
    sqlite3_result_error(ctx, "hsd_distance: a descriptor holds a value that is not finite (NaN or infinity)", -1);
    return;
  }
  sqlite3_result_double(ctx, std::sqrt(s));
}

void hsd_norm(sqlite3_context* ctx, int, sqlite3_value** argv) {
  if (sqlite3_value_type(argv[0]) == SQLITE_NULL) {
    sqlite3_result_null(ctx);
    return;
  }
  const float* a = nullptr;
  int n = 0;
  if (!descriptor_arg(ctx, argv[0], "hsd_norm", &a, &n)) return;
  double s = 0;
  for (int i = 0; i < n; ++i) s += double(at(a, i)) * at(a, i);
  if (!std::isfinite(s)) {
    sqlite3_result_error(ctx, "hsd_norm: the descriptor holds a value that is not finite (NaN or infinity)", -1);
    return;
  }
  sqlite3_result_double(ctx, std::sqrt(s));
}

// ---- the per-connection context of the table-valued functions ----

// The stored FLANN index of a scale (migrations/0004), when it covers exactly the scale's
// fresh descriptors: every point of its tree a fresh region, no region missing, nothing added
// beside the tree or removed since the build. Anything else (no index, another build, points
// added or removed since, a damaged blob) and similar_regions scans exactly.
struct IndexCache {
  bool usable = false;
  std::string why;                  // why not, when not
  AnnIndex index;
  std::vector<std::int64_t> slots;  // region id per point
};

struct ScaleCache {
  ScaleDescriptors sd;
  std::vector<float> norms;                                 // squared norm per row
  std::unordered_map<std::int64_t, std::size_t> row_of;     // region id -> row
  IndexCache ann;
};

// Leaves FLANN visits per search in index mode: recompute --approx's default budget.
constexpr int kIndexChecks = 1024;

void load_index(const std::string& path, std::int64_t ps, std::size_t scale_index, ScaleCache& sc) {
  IndexCache& c = sc.ann;
  try {
    detail::Connection db(path, false, true);
    detail::Statement s = db.prepare(detail::statement("ann_index"));
    s.bind(1, ps).bind(2, std::int64_t(scale_index));
    if (!s.step()) {
      c.why = "no stored index (recompute --approx builds one)";
      return;
    }
    const std::size_t dim = sc.sd.dimension, rows = sc.sd.region_ids.size();
    if (s.text(1) != AnnIndex::flann_version() || std::size_t(s.integer(2)) != dim) {
      c.why = "the stored index is of another FLANN version or dimension";
      return;
    }
    const auto slots = s.blob(3);
    const auto data = s.blob(5);
    detail::Sha256 h;
    h.update(data.data(), data.size());
    if (slots.size() % sizeof(std::int64_t) != 0 || h.hex() != s.text(6)) {
      c.why = "the stored index is damaged";
      return;
    }
    c.slots.resize(slots.size() / sizeof(std::int64_t));
    if (!c.slots.empty()) std::memcpy(c.slots.data(), slots.data(), slots.size());
    if (c.slots.size() != rows || std::size_t(s.integer(4)) != rows) {
      c.why = "the stored index does not cover the current descriptors (points added or removed since its build)";
      return;
    }
    std::vector<float> dataset(rows * dim);
    std::vector<char> seen(rows, 0);
    for (std::size_t k = 0; k < rows; ++k) {
      const auto it = sc.row_of.find(c.slots[k]);
      if (it == sc.row_of.end() || seen[it->second]) {
        c.why = "the stored index does not cover the current descriptors";
        return;
      }
      seen[it->second] = 1;
      std::memcpy(dataset.data() + k * dim, sc.sd.values.data() + it->second * dim, dim * sizeof(float));
    }
    AnnParams kmeans, kdtree;
    kdtree.kind = AnnParams::Kind::kdtree;
    const std::string algorithm = s.text(0);
    const AnnParams* params = algorithm == kmeans.describe() ? &kmeans : algorithm == kdtree.describe() ? &kdtree : nullptr;
    if (!params) {
      c.why = "the stored index has parameters this build does not read (" + algorithm + ")";
      return;
    }
    Result<AnnIndex> index = AnnIndex::load(std::span<const std::uint8_t>(data.data(), data.size()), std::move(dataset),
                                            dim, *params, rows);
    if (!index.ok()) {
      c.why = "the stored index is damaged: " + index.status().message();
      return;
    }
    c.index = std::move(*index);
    c.usable = true;
  } catch (const detail::Failure& f) {
    c.why = f.status.message();
  } catch (const std::exception& e) {
    c.why = e.what();
  }
}

struct Context {
  sqlite3* host = nullptr;
  std::unique_ptr<Database> db;  // read-only, on the host connection's file
  std::int64_t version = -1;     // PRAGMA data_version when the caches were filled
  std::map<std::pair<std::int64_t, double>, ScaleCache> scales;
  std::map<std::string, PreparedRetrieval> retrievals;
  std::map<std::int64_t, std::string> mesh_names;
  std::map<std::int64_t, std::vector<double>> set_scales;  // parameter set -> its scales
};

// The library's Database on the host's file, with the caches made current. Throws nothing:
// the message goes to *why.
Database* database(Context& c, std::string& why) {
  if (!c.db) {
    const char* file = sqlite3_db_filename(c.host, "main");
    if (!file || !*file) {
      why = "needs a database file (this connection's main database is in memory or temporary)";
      return nullptr;
    }
    OpenOptions ro;
    ro.read_only = true;
    Result<std::unique_ptr<Database>> db = Database::open(file, ro);
    if (!db.ok()) {
      why = db.status().message();
      return nullptr;
    }
    c.db = std::move(*db);
  }
  Result<QueryResult> v = c.db->query("PRAGMA data_version");
  if (!v.ok() || v->rows.empty()) {
    why = v.ok() ? "cannot read the data version" : v.status().message();
    return nullptr;
  }
  const std::int64_t version = v->rows[0][0].integer;
  if (version != c.version) {
    c.scales.clear();
    c.retrievals.clear();
    c.mesh_names.clear();
    c.set_scales.clear();
    c.version = version;
  }
  return c.db.get();
}

// ---- virtual-table plumbing shared by both functions ----

struct Table {
  sqlite3_vtab base{};
  Context* context = nullptr;
};

struct Row {
  std::vector<std::int64_t> ints;
  std::vector<std::string> texts;
  double real = 0;
  bool real_null = false;
};

struct Cursor {
  sqlite3_vtab_cursor base{};
  std::vector<Row> rows;
  std::size_t at = 0;
};

void set_error(sqlite3_vtab* vtab, const std::string& message) {
  sqlite3_free(vtab->zErrMsg);
  vtab->zErrMsg = sqlite3_mprintf("%s", message.c_str());
}

int open_cursor(sqlite3_vtab*, sqlite3_vtab_cursor** out) {
  *out = &(new Cursor)->base;
  return SQLITE_OK;
}
int close_cursor(sqlite3_vtab_cursor* c) {
  delete reinterpret_cast<Cursor*>(c);
  return SQLITE_OK;
}
int next(sqlite3_vtab_cursor* c) {
  ++reinterpret_cast<Cursor*>(c)->at;
  return SQLITE_OK;
}
int eof(sqlite3_vtab_cursor* c) {
  auto* k = reinterpret_cast<Cursor*>(c);
  return k->at >= k->rows.size();
}
int rowid(sqlite3_vtab_cursor* c, sqlite3_int64* id) {
  *id = sqlite3_int64(reinterpret_cast<Cursor*>(c)->at + 1);
  return SQLITE_OK;
}
int disconnect(sqlite3_vtab* v) {
  delete reinterpret_cast<Table*>(v);
  return SQLITE_OK;
}

// Hidden argument columns `first`..`first + count - 1`: equality constraints on them become
// xFilter's arguments in column order; idxNum is the bitmask of those given. `required` of
// them must be: a required one that is not usable yet (a join's other side first) is
// SQLITE_CONSTRAINT, so the planner tries another order; one not given at all is a plan with
// kMissingArgument set, at a prohibitive cost, whose xFilter names what is missing (SQLite's
// own "no query solution" names nothing).
constexpr int kMissingArgument = 1 << 20;
int best_index(sqlite3_index_info* info, int first, int count, int required) {
  int position[16] = {};
  int mask = 0, mentioned = 0;
  for (int i = 0; i < info->nConstraint; ++i) {
    const auto& c = info->aConstraint[i];
    const int arg = c.iColumn - first;
    if (arg < 0 || arg >= count) continue;
    mentioned |= 1 << arg;
    if (!c.usable) {
      if (arg < required) return SQLITE_CONSTRAINT;
      continue;
    }
    if (c.op != SQLITE_INDEX_CONSTRAINT_EQ) continue;
    mask |= 1 << arg;
    position[arg] = i + 1;
  }
  const int all_required = (1 << required) - 1;
  const bool missing = (mentioned & all_required) != all_required;
  if ((mask & all_required) != all_required && !missing) return SQLITE_CONSTRAINT;
  int next_arg = 1;
  for (int arg = 0; arg < count; ++arg)
    if (mask & (1 << arg)) {
      info->aConstraintUsage[position[arg] - 1].argvIndex = next_arg++;
      info->aConstraintUsage[position[arg] - 1].omit = 1;
    }
  info->idxNum = missing ? mask | kMissingArgument : mask;
  info->estimatedCost = missing ? 1e300 : 1000;
  info->estimatedRows = missing ? 1 : 10;
  return SQLITE_OK;
}

// The arguments xFilter received, by hidden-column position (nullptr where not given).
std::vector<sqlite3_value*> arguments(int mask, int count, int argc, sqlite3_value** argv) {
  mask &= ~kMissingArgument;
  std::vector<sqlite3_value*> out(std::size_t(count), nullptr);
  int k = 0;
  for (int arg = 0; arg < count; ++arg)
    if ((mask & (1 << arg)) && k < argc) out[std::size_t(arg)] = argv[k++];
  return out;
}

bool integer_arg(sqlite3_value* v, const char* what, std::int64_t& out, std::string& why) {
  if (!v) return true;
  if (sqlite3_value_type(v) != SQLITE_INTEGER) {
    why = std::string(what) + " must be an integer";
    return false;
  }
  out = sqlite3_value_int64(v);
  return true;
}

// An integer argument that must be 0 or 1 (a flag); left unchanged when not given.
bool flag_arg(sqlite3_value* v, const char* what, std::int64_t& out, std::string& why) {
  if (!integer_arg(v, (std::string(what) + " (0 or 1)").c_str(), out, why)) return false;
  if (out == 0 || out == 1) return true;
  why = std::string(what) + " must be 0 or 1, not " + std::to_string(out);
  return false;
}

// xConnect of both tables: declares `schema` and shares the connection's context.
int connect_table(sqlite3* db, void* aux, sqlite3_vtab** out, const char* schema) {
  const int rc = sqlite3_declare_vtab(db, schema);
  if (rc != SQLITE_OK) return rc;
  auto* t = new Table;
  t->context = static_cast<Context*>(aux);
  *out = &t->base;
  return SQLITE_OK;
}

// ---- similar_regions ----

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
                                    "JOIN meshes m ON m.id = r.mesh_id WHERE r.id = " + std::to_string(region));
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
    const std::size_t scale_index = std::size_t(at_scale - scales.begin());
    load_index(sqlite3_db_filename(c.host, "main"), ps, scale_index, cache);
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
    if (Status st = sc.ann.index.knn(std::span<const float>(q, dim), want, kIndexChecks, ids, dists, 1); !st.ok()) {
      fail_similar(t, st.message());
      return SQLITE_ERROR;
    }
    std::vector<std::pair<double, std::size_t>> ranked;
    for (std::size_t id : ids) {
      if (id >= sc.ann.slots.size()) continue;
      const auto found = sc.row_of.find(sc.ann.slots[id]);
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

// ---- retrieve ----

int retrieve_connect(sqlite3* db, void* aux, int, const char* const*, sqlite3_vtab** out, char**) {
  return connect_table(db, aux, out,
                       "CREATE TABLE x(rank INTEGER, mesh TEXT, class TEXT, cost REAL, query HIDDEN, k_points HIDDEN,"
                       " top HIDDEN, method HIDDEN, classification HIDDEN, stale HIDDEN, plain HIDDEN)");
}

int retrieve_best_index(sqlite3_vtab*, sqlite3_index_info* info) { return best_index(info, 4, 7, 1); }

int retrieve_filter(sqlite3_vtab_cursor* cursor, int mask, const char*, int argc, sqlite3_value** argv) {
  auto* k = reinterpret_cast<Cursor*>(cursor);
  auto* t = reinterpret_cast<Table*>(cursor->pVtab);
  k->rows.clear();
  k->at = 0;
  auto fail = [&](const std::string& why) {
    set_error(&t->base, "retrieve: " + why);
    return SQLITE_ERROR;
  };
  const std::vector<sqlite3_value*> a = arguments(mask, 7, argc, argv);
  if (!a[0])
    return fail("the query argument is missing: retrieve(MESH[, K_POINTS, TOP, METHOD, CLASSIFICATION, STALE, PLAIN]), or WHERE "
                "query = ...");
  if (sqlite3_value_type(a[0]) != SQLITE_TEXT) return fail("the query must be a mesh name (text)");
  const std::string mesh = reinterpret_cast<const char*>(sqlite3_value_text(a[0]));
  std::string why;
  std::int64_t k_points = 3, top = 10;
  if (!integer_arg(a[1], "k_points", k_points, why) || !integer_arg(a[2], "top", top, why)) return fail(why);
  if (k_points < 1 || k_points > 64) return fail("k_points must be 1 to 64, not " + std::to_string(k_points));
  if (top < 0 || top > 1000000) return fail("top must be 0 (all) to 1000000, not " + std::to_string(top));
  RetrievalQuery query;
  query.k = std::size_t(k_points);
  query.top = std::size_t(top);
  std::string method = "distinction";
  if (a[3] && sqlite3_value_type(a[3]) != SQLITE_NULL) {  // NULL: the default, so later arguments can be given
    if (sqlite3_value_type(a[3]) != SQLITE_TEXT) return fail("method must be text (distinction, random, ...)");
    method = reinterpret_cast<const char*>(sqlite3_value_text(a[3]));
    if (!parse_selection(method, query.method)) return fail("no selection method named '" + method + "'");
  }
  if (a[4] && sqlite3_value_type(a[4]) != SQLITE_NULL) {  // NULL: the only one
    if (sqlite3_value_type(a[4]) != SQLITE_TEXT) return fail("classification must be text (a classification's name)");
    query.classification = reinterpret_cast<const char*>(sqlite3_value_text(a[4]));
  }
  std::int64_t stale = 0;
  if (!flag_arg(a[5], "stale", stale, why)) return fail(why);
  query.allow_stale = stale == 1;
  std::int64_t plain = 0;  // 1: the paper's matching alone (distinct query --plain)
  if (!flag_arg(a[6], "plain", plain, why)) return fail(why);
  if (plain == 1) query.settings = query.settings.as_plain();
  Context& c = *t->context;
  Database* db = database(c, why);
  if (!db) return fail(why);
  const std::string key = method + " " + std::to_string(k_points) + " " + std::to_string(stale) + " " + std::to_string(plain) + " " + query.classification;
  auto it = c.retrievals.find(key);
  if (it == c.retrievals.end()) {
    RetrievalQuery prepared_for = query;
    prepared_for.top = 0;
    Result<PreparedRetrieval> p = db->prepare_retrieval(prepared_for);
    if (!p.ok()) return fail(p.status().message());
    it = c.retrievals.emplace(key, std::move(*p)).first;
  }
  Result<RetrievalReport> report = db->retrieve(mesh, it->second);
  if (!report.ok()) return fail(report.status().message());
  for (std::size_t j = 0; j < report->results.size() && (top == 0 || j < std::size_t(top)); ++j) {
    const RetrievalResult& r = report->results[j];
    Row row;
    row.ints = {std::int64_t(j + 1)};
    row.texts = {r.mesh, r.class_name};
    row.real = r.cost;
    row.real_null = !std::isfinite(r.cost);
    k->rows.push_back(std::move(row));
  }
  return SQLITE_OK;
}

int retrieve_column(sqlite3_vtab_cursor* cursor, sqlite3_context* ctx, int column) {
  const Row& r = reinterpret_cast<Cursor*>(cursor)->rows[reinterpret_cast<Cursor*>(cursor)->at];
  switch (column) {
    case 0: sqlite3_result_int64(ctx, r.ints[0]); break;
    case 1: sqlite3_result_text(ctx, r.texts[0].c_str(), -1, SQLITE_TRANSIENT); break;
    case 2:
      if (r.texts[1].empty()) sqlite3_result_null(ctx);
      else sqlite3_result_text(ctx, r.texts[1].c_str(), -1, SQLITE_TRANSIENT);
      break;
    case 3:
      if (r.real_null) sqlite3_result_null(ctx);
      else sqlite3_result_double(ctx, r.real);
      break;
    default: sqlite3_result_null(ctx); break;
  }
  return SQLITE_OK;
}

sqlite3_module make_module(int (*connect)(sqlite3*, void*, int, const char* const*, sqlite3_vtab**, char**),
                           int (*index)(sqlite3_vtab*, sqlite3_index_info*),
                           int (*filter)(sqlite3_vtab_cursor*, int, const char*, int, sqlite3_value**),
                           int (*column)(sqlite3_vtab_cursor*, sqlite3_context*, int)) {
  sqlite3_module m{};
  m.iVersion = 0;
  m.xCreate = nullptr;  // eponymous only: no CREATE VIRTUAL TABLE
  m.xConnect = connect;
  m.xBestIndex = index;
  m.xDisconnect = disconnect;
  m.xDestroy = disconnect;
  m.xOpen = open_cursor;
  m.xClose = close_cursor;
  m.xFilter = filter;
  m.xNext = next;
  m.xEof = eof;
  m.xColumn = column;
  m.xRowid = rowid;
  return m;
}

const sqlite3_module kSimilar = make_module(similar_connect, similar_best_index, similar_filter, similar_column);
const sqlite3_module kRetrieve = make_module(retrieve_connect, retrieve_best_index, retrieve_filter, retrieve_column);

void destroy_context(void* p) { delete static_cast<Context*>(p); }

}  // namespace

int register_sql_functions(sqlite3* db, char** error) {
  auto report = [&](int rc, const char* what) {
    if (rc != SQLITE_OK && error) *error = sqlite3_mprintf("distinct: cannot register %s: %s", what, sqlite3_errmsg(db));
    return rc;
  };
  const int flags = SQLITE_UTF8 | SQLITE_DETERMINISTIC | SQLITE_INNOCUOUS;
  if (int rc = sqlite3_create_function_v2(db, "hsd_distance", 2, flags, nullptr, hsd_distance, nullptr, nullptr, nullptr))
    return report(rc, "hsd_distance");
  if (int rc = sqlite3_create_function_v2(db, "hsd_norm", 1, flags, nullptr, hsd_norm, nullptr, nullptr, nullptr))
    return report(rc, "hsd_norm");
  // One context per connection, shared by both tables, owned by the first module (SQLite
  // frees it with the connection, or at once if registering fails).
  auto* context = new Context;
  context->host = db;
  if (int rc = sqlite3_create_module_v2(db, "retrieve", &kRetrieve, context, destroy_context))
    return report(rc, "retrieve");
  if (int rc = sqlite3_create_module_v2(db, "similar_regions", &kSimilar, context, nullptr))
    return report(rc, "similar_regions");
  return SQLITE_OK;
}

}  // namespace distinct
