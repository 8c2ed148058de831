// The SQL functions' shared parts: see vtab.h.
#include "sqlfn/vtab.h"

namespace distinct::detail {
namespace {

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

}  // namespace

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

void set_error(sqlite3_vtab* vtab, const std::string& message) {
  sqlite3_free(vtab->zErrMsg);
  vtab->zErrMsg = sqlite3_mprintf("%s", message.c_str());
}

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

bool flag_arg(sqlite3_value* v, const char* what, std::int64_t& out, std::string& why) {
  if (!integer_arg(v, (std::string(what) + " (0 or 1)").c_str(), out, why)) return false;
  if (out == 0 || out == 1) return true;
  why = std::string(what) + " must be 0 or 1, not " + std::to_string(out);
  return false;
}

int connect_table(sqlite3* db, void* aux, sqlite3_vtab** out, const char* schema) {
  const int rc = sqlite3_declare_vtab(db, schema);
  if (rc != SQLITE_OK) return rc;
  auto* t = new Table;
  t->context = static_cast<Context*>(aux);
  *out = &t->base;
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

}  // namespace distinct::detail
