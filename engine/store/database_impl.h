// Internal state of an open Database, shared by database.cpp, ingest.cpp and classify.cpp.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "distinct/store.h"
#include "store/schema.h"
#include "store/sqlite.h"

namespace distinct {

namespace detail {
// PRAGMA quick_check of the whole file, or with `tables` of the schema tree, the freelist and
// each named table with its indexes (what a write into them can reach): the problems found.
std::vector<std::string> damage(const Connection& db, const std::vector<std::string>& tables = {});
// Fails with corruption naming the problems (none: returns).
void fail_if_damaged(const std::string& path, const std::vector<std::string>& problems);
}  // namespace detail

struct Database::Impl {
  std::unique_ptr<detail::Connection> db;
  std::string path;
  bool read_only = false;
  int schema_version = 0;

  detail::Statement prepare(const std::string& statement_name) const {
    return db->prepare(detail::statement(statement_name));
  }
  void require_writable() const;
  // PRAGMA quick_check (every page and index entry, not the index-to-table correspondence):
  // the problems found, empty when the file is sound. ~0.7 s per GB in the page cache.
  // With `tables`: only the schema tree and the freelist (quick_check(sqlite_schema)) and
  // each named table with its indexes, i.e. what a write into those tables can reach.
  std::vector<std::string> damage(const std::vector<std::string>& tables = {}) const;
  // Id of the classification `name`, created (version 1) if absent and `create`; 0 if absent.
  std::int64_t classification_id(const std::string& name, bool create, const std::string& source = "");
  // Id of class `name` in classification `cf`, created at the root if absent.
  std::int64_t class_id(std::int64_t cf, const std::string& name);
  void bump(std::int64_t classification_id);
  // Attaches pending memberships waiting for a mesh called `name` (or m<ID> for an id).
  void attach_pending(std::int64_t mesh_id, const std::string& name);
};

}  // namespace distinct
