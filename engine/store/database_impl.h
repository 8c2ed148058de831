// Internal state of an open Database, shared by database.cpp, ingest.cpp and classify.cpp.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "distinct/store.h"
#include "store/schema.h"
#include "store/sqlite.h"

namespace distinct {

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
  std::vector<std::string> damage() const;
  // Fails with corruption (naming the problems) before a write into a damaged file.
  void require_undamaged() const;
  // Id of the classification `name`, created (version 1) if absent and `create`; 0 if absent.
  std::int64_t classification_id(const std::string& name, bool create, const std::string& source = "");
  // Id of class `name` in classification `cf`, created at the root if absent.
  std::int64_t class_id(std::int64_t cf, const std::string& name);
  void bump(std::int64_t classification_id);
  // Attaches pending memberships waiting for a mesh called `name` (or m<ID> for an id).
  void attach_pending(std::int64_t mesh_id, const std::string& name);
};

}  // namespace distinct
