// The SQL text embedded at build time (migrations/*.sql, sql/*.sql) and the schema upgrade.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "store/sqlite.h"

namespace distinct::detail {

struct SqlFile {
  const char* name;  // file name, e.g. "0001_meshes_classifications.sql"
  const char* text;  // its contents
};

extern const SqlFile kMigrations[];  // sorted by name; "NNNN_" prefixes are versions 1..N
extern const std::size_t kMigrationsCount;
extern const SqlFile kSqlFiles[];    // sql/*.sql
extern const std::size_t kSqlFilesCount;

// The schema version this build writes (the number of migrations).
int latest_schema_version();

// The statement named `name` in sql/statements.sql ("-- name: NAME" blocks). Fails (internal)
// for an unknown name: a bug, not bad input.
const std::string& statement(const std::string& name);

// Brings the database to the latest schema, in one transaction, and (re)creates the views of
// sql/views.sql when they changed. Refuses a newer schema or a foreign database, leaving the
// file untouched. With read_only, only checks. Returns the schema version.
int migrate(Connection& db, bool read_only);

// A table, index or trigger of the latest schema (views aside: migrate() makes them again).
struct SchemaObject {
  std::string type, name, sql;
};
// Those of the latest schema that `db` lacks (dropped by hand, say), tables first. Cheap: one
// read of sqlite_schema (the expected list is made once per process, from the migrations run
// on an in-memory database).
std::vector<SchemaObject> missing_schema(Connection& db);
// Makes the missing ones again, empty, in one transaction; returns them. What they held is
// for the caller to recompute (recompute does: an empty profiles table is pairs to compute).
std::vector<SchemaObject> restore_schema(Connection& db);

}  // namespace distinct::detail
