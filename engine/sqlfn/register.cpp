// Registers the SQL functions (distinct/sql_functions.h) on a connection, and on every
// connection the store opens: the store's connection hook (store/hooks.h) is set when the
// library loads, so the store never names the functions.
#include "distinct/sql_functions.h"

#include <sqlite3.h>

#include "sqlfn/vtab.h"
#include "store/hooks.h"

namespace distinct {
namespace {

void destroy_context(void* p) { delete static_cast<detail::Context*>(p); }

}  // namespace

int register_sql_functions(sqlite3* db, char** error) {
  auto report = [&](int rc, const char* what) {
    if (rc != SQLITE_OK && error) *error = sqlite3_mprintf("distinct: cannot register %s: %s", what, sqlite3_errmsg(db));
    return rc;
  };
  const int flags = SQLITE_UTF8 | SQLITE_DETERMINISTIC | SQLITE_INNOCUOUS;
  if (int rc = sqlite3_create_function_v2(db, "hsd_distance", 2, flags, nullptr, detail::hsd_distance, nullptr, nullptr, nullptr))
    return report(rc, "hsd_distance");
  if (int rc = sqlite3_create_function_v2(db, "hsd_norm", 1, flags, nullptr, detail::hsd_norm, nullptr, nullptr, nullptr))
    return report(rc, "hsd_norm");
  // One context per connection, shared by both tables, owned by the first module (SQLite
  // frees it with the connection, or at once if registering fails).
  auto* context = new detail::Context;
  context->host = db;
  if (int rc = sqlite3_create_module_v2(db, "retrieve", &detail::kRetrieve, context, destroy_context))
    return report(rc, "retrieve");
  if (int rc = sqlite3_create_module_v2(db, "similar_regions", &detail::kSimilarRegions, context, nullptr))
    return report(rc, "similar_regions");
  return SQLITE_OK;
}


namespace {
[[maybe_unused]] const bool kRegistered = detail::add_connection_hook(register_sql_functions);
}  // namespace

}  // namespace distinct
