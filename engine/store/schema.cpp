// Schema migrations (forward-only, numbered migrations/NNNN_*.sql, applied in one
// transaction, recorded in schema_migrations and PRAGMA user_version) and the named
// statements of sql/statements.sql.
#include "store/schema.h"

#include <cstdio>
#include <map>
#include <set>
#include <string_view>
#include <vector>

#include "util/failure.h"
#include "util/sha256.h"

namespace distinct::detail {
namespace {

constexpr std::int64_t kApplicationId = 0x44535443;  // "DSTC", in the SQLite header

const SqlFile* sql_file(std::string_view name) {
  for (std::size_t i = 0; i < kSqlFilesCount; ++i)
    if (name == kSqlFiles[i].name) return &kSqlFiles[i];
  return nullptr;
}

std::int64_t pragma(Connection& db, const char* name) {
  Statement s = db.prepare(std::string("PRAGMA ") + name);
  return s.step() ? s.integer(0) : 0;
}

std::string views_hash() {
  const SqlFile* views = sql_file("views.sql");
  return sha256_hex(views ? std::string_view(views->text) : std::string_view());
}

// Views are dropped before migrations run (a migration may rebuild a table a view reads:
// renaming the rebuilt table checks every view) and made again after them.
void drop_views(Connection& db) {
  std::vector<std::string> old;
  {
    Statement s = db.prepare("SELECT name FROM sqlite_master WHERE type = 'view'");
    while (s.step()) old.push_back(s.text(0));
  }
  for (const std::string& v : old) db.exec("DROP VIEW \"" + v + "\"");
}

void create_views(Connection& db) {
  if (const SqlFile* views = sql_file("views.sql")) db.exec(views->text);
  db.prepare("INSERT INTO meta (key, value) VALUES ('views_hash', ?1) ON CONFLICT (key) DO UPDATE SET value = excluded.value")
      .bind(1, views_hash())
      .run();
}

}  // namespace

int latest_schema_version() {
  // Migrations must be numbered 0001, 0002, ... without gaps: checked once.
  static const int version = [] {
    for (std::size_t i = 0; i < kMigrationsCount; ++i) {
      char prefix[32];
      std::snprintf(prefix, sizeof prefix, "%04zu_", i + 1);
      if (std::string_view(kMigrations[i].name).substr(0, 5) != prefix)
        fail(ErrorCode::internal, std::string("migration out of sequence: ") + kMigrations[i].name);
    }
    return int(kMigrationsCount);
  }();
  return version;
}

const std::string& statement(const std::string& name) {
  static const std::map<std::string, std::string> statements = [] {
    std::map<std::string, std::string> out;
    const SqlFile* file = sql_file("statements.sql");
    if (!file) return out;
    std::string_view text = file->text;
    constexpr std::string_view marker = "-- name: ";
    std::size_t pos = text.find(marker);
    while (pos != std::string_view::npos) {
      const std::size_t name_end = text.find('\n', pos);
      const std::string key(text.substr(pos + marker.size(), name_end - pos - marker.size()));
      const std::size_t next = text.find(marker, name_end);
      out[key] = std::string(text.substr(name_end + 1, next == std::string_view::npos ? next : next - name_end - 1));
      pos = next;
    }
    return out;
  }();
  auto it = statements.find(name);
  if (it == statements.end()) fail(ErrorCode::internal, "no SQL statement named " + name);
  return it->second;
}

int migrate(Connection& db, bool read_only) {
  const int latest = latest_schema_version();
  const std::int64_t current = pragma(db, "user_version");
  const std::int64_t app = pragma(db, "application_id");
  // user_version is a signed 32-bit field any byte flip can change: only 0..latest is known.
  if (current < 0)
    fail(ErrorCode::corruption, db.path() + ": schema version " + std::to_string(current) +
                                    " is not one distinct writes (damaged header?); the file was not changed");
  if (current == 0) {
    Statement s = db.prepare("SELECT count(*) FROM sqlite_master");
    s.step();
    if (s.integer(0) > 0 || app != 0)
      fail(ErrorCode::corruption, db.path() + ": not a distinct database (an SQLite file with other contents)");
    if (read_only) fail(ErrorCode::not_found, db.path() + ": empty database; create it with `distinct init`");
  } else if (app != kApplicationId) {
    fail(ErrorCode::corruption, db.path() + ": not a distinct database (foreign application id)");
  }
  if (current > latest)
    fail(ErrorCode::not_supported, db.path() + ": schema version " + std::to_string(current) +
                                       " is newer than this build of distinct supports (" + std::to_string(latest) +
                                       "); use a newer distinct. The file was not changed.");
  if (read_only) {
    if (current < latest)
      fail(ErrorCode::not_supported, db.path() + ": schema version " + std::to_string(current) +
                                         " needs an upgrade to " + std::to_string(latest) + "; open it for writing once");
    return int(current);
  }
  bool views_current = false;
  if (current == latest) {
    Statement s = db.prepare("SELECT value FROM meta WHERE key = 'views_hash'");
    views_current = s.step() && s.text(0) == views_hash();
    if (views_current) return latest;
  }
  // A new file: 16 KiB pages hold seven 2 KiB descriptors each; with the default 4 KiB every
  // descriptor would spill into an overflow page (measured: 2.8 MB per SHREC mesh vs 1.5).
  if (current == 0) db.exec("PRAGMA page_size = 16384");
  Transaction tx(db);
  db.exec(
      "CREATE TABLE IF NOT EXISTS schema_migrations (version INTEGER PRIMARY KEY, name TEXT NOT NULL, "
      "applied_at TEXT NOT NULL DEFAULT (strftime('%Y-%m-%dT%H:%M:%fZ', 'now')));"
      "CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);");
  drop_views(db);
  for (std::int64_t v = current + 1; v <= latest; ++v) {
    db.exec(kMigrations[v - 1].text);
    db.prepare("INSERT INTO schema_migrations (version, name) VALUES (?1, ?2)").bind(1, v).bind(2, kMigrations[v - 1].name).run();
  }
  db.exec("PRAGMA user_version = " + std::to_string(latest));
  db.exec("PRAGMA application_id = " + std::to_string(kApplicationId));
  create_views(db);
  tx.commit();
  return latest;
}

namespace {

const std::vector<SchemaObject>& expected_schema() {
  static const std::vector<SchemaObject> objects = [] {
    Connection mem(":memory:", true, false);
    migrate(mem, false);
    std::vector<SchemaObject> out;
    Statement s = mem.prepare(
        "SELECT type, name, sql FROM sqlite_schema WHERE type IN ('table', 'index', 'trigger') AND sql IS NOT NULL "
        "AND name NOT LIKE 'sqlite_%' ORDER BY CASE type WHEN 'table' THEN 0 WHEN 'index' THEN 1 ELSE 2 END, name");
    while (s.step()) out.push_back({s.text(0), s.text(1), s.text(2)});
    return out;
  }();
  return objects;
}

}  // namespace

std::vector<SchemaObject> missing_schema(Connection& db) {
  std::set<std::pair<std::string, std::string>> present;
  {
    Statement s = db.prepare("SELECT type, name FROM sqlite_schema");
    while (s.step()) present.emplace(s.text(0), s.text(1));
  }
  std::vector<SchemaObject> out;
  for (const SchemaObject& o : expected_schema())
    if (!present.count({o.type, o.name})) out.push_back(o);
  return out;
}

std::vector<SchemaObject> restore_schema(Connection& db) {
  std::vector<SchemaObject> missing = missing_schema(db);
  if (missing.empty()) return missing;
  Transaction tx(db);
  for (const SchemaObject& o : missing) db.exec(o.sql);
  tx.commit();
  return missing;
}

}  // namespace distinct::detail
