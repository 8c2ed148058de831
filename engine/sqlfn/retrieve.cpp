// retrieve(query [, k_points, top, method, classification, stale, plain]) (docs/sql-functions.md):
// `distinct query` (the paper's retrieval, Sec. 5) as a table, through a prepared retrieval
// kept per setting in the connection's context.
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "sqlfn/vtab.h"

namespace distinct::detail {
namespace {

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

}  // namespace

const sqlite3_module kRetrieve = make_module(retrieve_connect, retrieve_best_index, retrieve_filter, retrieve_column);

}  // namespace distinct::detail
