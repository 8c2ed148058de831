// The SQL functions' shared parts (distinct/sql_functions.h; docs/sql-functions.md): the
// per-connection context of the table-valued functions (a read-only Database of this library
// on the host connection's file, and its caches, dropped whenever the file changed since they
// were filled: PRAGMA data_version) and the plumbing of SQLite's eponymous virtual tables.
// Internal to sqlfn/.
#pragma once

#include <sqlite3.h>

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "distinct/evaluation.h"
#include "distinct/store.h"

namespace distinct::detail {

// ---- scalar functions (scalar.cpp) ----
void hsd_distance(sqlite3_context* ctx, int argc, sqlite3_value** argv);
void hsd_norm(sqlite3_context* ctx, int argc, sqlite3_value** argv);

// ---- the per-connection context ----

// One scale's fresh descriptors, kept for similar_regions, with the stored index when it
// covers them exactly (Database::stored_ann_index).
struct ScaleCache {
  ScaleDescriptors sd;
  std::vector<float> norms;                              // squared norm per row
  std::unordered_map<std::int64_t, std::size_t> row_of;  // region id -> row
  StoredAnnIndex ann;
};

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
// the message goes to `why` (and nullptr is returned).
Database* database(Context& c, std::string& why);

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

void set_error(sqlite3_vtab* vtab, const std::string& message);

// Hidden argument columns `first`..`first + count - 1`: equality constraints on them become
// xFilter's arguments in column order; idxNum is the bitmask of those given. `required` of
// them must be: a required one that is not usable yet (a join's other side first) is
// SQLITE_CONSTRAINT, so the planner tries another order; one not given at all is a plan with
// kMissingArgument set, at a prohibitive cost, whose xFilter names what is missing (SQLite's
// own "no query solution" names nothing).
constexpr int kMissingArgument = 1 << 20;
int best_index(sqlite3_index_info* info, int first, int count, int required);

// The arguments xFilter received, by hidden-column position (nullptr where not given).
std::vector<sqlite3_value*> arguments(int mask, int count, int argc, sqlite3_value** argv);

// An integer argument; left unchanged when not given (v null). False, with `why`, otherwise.
bool integer_arg(sqlite3_value* v, const char* what, std::int64_t& out, std::string& why);
// An integer argument that must be 0 or 1 (a flag); left unchanged when not given.
bool flag_arg(sqlite3_value* v, const char* what, std::int64_t& out, std::string& why);

// xConnect of both tables: declares `schema` and shares the connection's context.
int connect_table(sqlite3* db, void* aux, sqlite3_vtab** out, const char* schema);

// An eponymous-only module (no CREATE VIRTUAL TABLE) with these callbacks.
sqlite3_module make_module(int (*connect)(sqlite3*, void*, int, const char* const*, sqlite3_vtab**, char**),
                           int (*index)(sqlite3_vtab*, sqlite3_index_info*),
                           int (*filter)(sqlite3_vtab_cursor*, int, const char*, int, sqlite3_value**),
                           int (*column)(sqlite3_vtab_cursor*, sqlite3_context*, int));

// ---- the table-valued functions ----
extern const sqlite3_module kSimilarRegions;  // similar_regions.cpp
extern const sqlite3_module kRetrieve;        // retrieve.cpp

}  // namespace distinct::detail
