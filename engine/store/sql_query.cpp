// Database::query: one read-only SQL statement of the caller's, with bound parameters, under
// an authorizer and time, row and memory limits (docs/store.md "SQL").
#include <sqlite3.h>

#include <string_view>
#include <variant>

#include "store/database_impl.h"
#include "util/failure.h"
#include "util/text.h"

namespace distinct {

using detail::fail;
using detail::guarded;
using detail::Statement;

namespace {

// The authorizer of Database::query (SQLite's sqlite3_set_authorizer, consulted while a
// statement is prepared): reads and functions pass; ATTACH and DETACH (a second file, such
// as a crafted FTS3 database), fts3_tokenizer() (it takes a raw function pointer: Debian's
// SQLite enables it), load_extension() and any pragma outside a read-only list are denied.
// sqlite3_stmt_readonly() then refuses writes. Chosen over SQLITE_LIMIT_ATTACHED alone
// because it also closes the tokenizer and pragma doors, whatever the SQLite build enables.
int query_authorizer(void*, int action, const char* a, const char* b, const char*, const char*) {
  auto is = [](const char* s, std::initializer_list<const char*> names) {
    if (!s) return false;
    for (const char* n : names)
      if (sqlite3_stricmp(s, n) == 0) return true;
    return false;
  };
  switch (action) {
    case SQLITE_ATTACH:
    case SQLITE_DETACH: return SQLITE_DENY;
    case SQLITE_FUNCTION: return is(b, {"fts3_tokenizer", "load_extension"}) ? SQLITE_DENY : SQLITE_OK;
    case SQLITE_PRAGMA:
      // Pragmas that only describe the schema or check the file, with or without an argument.
      if (is(a, {"table_info", "table_xinfo", "table_list", "index_list", "index_info", "index_xinfo",
                 "foreign_key_list", "foreign_key_check", "integrity_check", "quick_check", "collation_list",
                 "function_list", "module_list", "pragma_list"}))
        return SQLITE_OK;
      // Pragmas that read a setting: only without a value (with one they would set it).
      if (!b && is(a, {"user_version", "application_id", "schema_version", "page_count", "page_size",
                       "freelist_count", "journal_mode", "encoding", "data_version", "compile_options",
                       "max_page_count", "auto_vacuum", "foreign_keys"}))
        return SQLITE_OK;
      return SQLITE_DENY;
    default: return SQLITE_OK;
  }
}

struct QueryClock {
  std::chrono::steady_clock::time_point deadline;
  bool expired = false;
};

int query_progress(void* p) {
  auto* clock = static_cast<QueryClock*>(p);
  if (std::chrono::steady_clock::now() < clock->deadline) return 0;
  clock->expired = true;
  return 1;  // interrupts the statement (SQLITE_INTERRUPT)
}

// Installs the authorizer and the progress handler for one query, removes them after.
class QueryGuard {
 public:
  QueryGuard(sqlite3* db, const QueryLimits& limits) : db_(db) {
    sqlite3_set_authorizer(db_, query_authorizer, nullptr);
    if (limits.timeout_seconds > 0) {
      clock_.deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                            std::chrono::duration<double>(limits.timeout_seconds));
      sqlite3_progress_handler(db_, 10000, query_progress, &clock_);
    }
  }
  ~QueryGuard() {
    sqlite3_progress_handler(db_, 0, nullptr, nullptr);
    sqlite3_set_authorizer(db_, nullptr, nullptr);
  }
  QueryGuard(const QueryGuard&) = delete;
  QueryGuard& operator=(const QueryGuard&) = delete;
  bool expired() const { return clock_.expired; }

 private:
  sqlite3* db_;
  QueryClock clock_;
};

// Binds `parameters` to the statement's `?`s; refuses a count that is not the statement's.
void bind_parameters(sqlite3_stmt* stmt, const std::vector<QueryParameter>& parameters) {
  const int wanted = sqlite3_bind_parameter_count(stmt);
  if (std::size_t(wanted) != parameters.size())
    fail(ErrorCode::invalid_argument, "the statement has " + std::to_string(wanted) + " parameter(s), " +
                                          std::to_string(parameters.size()) + " given");
  for (int i = 0; i < wanted; ++i) {
    const QueryParameter& p = parameters[std::size_t(i)];
    if (const auto* v = std::get_if<std::int64_t>(&p)) sqlite3_bind_int64(stmt, i + 1, *v);
    else if (const auto* d = std::get_if<double>(&p)) sqlite3_bind_double(stmt, i + 1, *d);
    else if (const auto* t = std::get_if<std::string>(&p))
      sqlite3_bind_text(stmt, i + 1, t->data(), int(t->size()), SQLITE_TRANSIENT);
    else sqlite3_bind_null(stmt, i + 1);
  }
}

}  // namespace

Result<QueryResult> Database::query(const std::string& sql, const QueryLimits& limits,
                                    const std::vector<QueryParameter>& parameters) {
  return guarded([&]() -> Result<QueryResult> {
    sqlite3* raw = impl_->db->raw();
    QueryGuard guard(raw, limits);
    sqlite3_stmt* stmt = nullptr;
    const char* tail = nullptr;
    if (const int rc = sqlite3_prepare_v2(raw, sql.c_str(), int(sql.size()), &stmt, &tail); rc != SQLITE_OK) {
      sqlite3_finalize(stmt);
      if (rc == SQLITE_AUTH || std::string_view(sqlite3_errmsg(raw)).starts_with("not authorized"))
        return Status(ErrorCode::invalid_argument,
                      std::string("not allowed in a read-only query: ") + sqlite3_errmsg(raw) +
                          " (ATTACH, DETACH, setting pragmas, fts3_tokenizer and load_extension are refused)");
      impl_->db->fail(rc, "preparing SQL");
    }
    if (!stmt) return Status(ErrorCode::invalid_argument, "empty SQL statement");
    Statement s(*impl_->db, stmt);
    // Only one statement: anything but whitespace and comments after it is refused, not ignored.
    if (tail && *tail) {
      sqlite3_stmt* next = nullptr;
      const int rc = sqlite3_prepare_v2(raw, tail, -1, &next, nullptr);
      sqlite3_finalize(next);
      if (rc != SQLITE_OK || next)
        return Status(ErrorCode::invalid_argument,
                      "more than one SQL statement; run them one at a time (nothing was run)");
    }
    if (!s.read_only()) return Status(ErrorCode::invalid_argument, "only read-only SQL is allowed here");
    bind_parameters(stmt, parameters);
    QueryResult r;
    for (int i = 0; i < s.columns(); ++i) r.columns.emplace_back(s.column_name(i));
    std::size_t bytes = 0;
    for (;;) {
      const int rc = sqlite3_step(stmt);
      if (rc == SQLITE_DONE) break;
      if (rc != SQLITE_ROW) {
        if (guard.expired())
          return Status(ErrorCode::resource_limit, "query stopped after " + detail::number_text(limits.timeout_seconds) +
                                                       " s, the time limit (raise it, or narrow the query)");
        impl_->db->fail(rc, "running SQL");
      }
      if (limits.max_rows && r.rows.size() >= limits.max_rows)
        return Status(ErrorCode::resource_limit, "query returns more than " + std::to_string(limits.max_rows) +
                                                     " rows, the row limit (add LIMIT, or raise the limit)");
      std::vector<QueryResult::Value> row;
      for (int i = 0; i < s.columns(); ++i) {
        QueryResult::Value v;
        switch (s.type(i)) {
          case SQLITE_INTEGER:
            v.type = QueryResult::Type::integer;
            v.text = s.text(i);
            v.integer = s.integer(i);
            break;
          case SQLITE_FLOAT:
            v.type = QueryResult::Type::real;
            v.text = s.text(i);
            v.real = s.real(i);
            break;
          case SQLITE_TEXT: v.type = QueryResult::Type::text; v.text = s.text(i); break;
          case SQLITE_BLOB: {
            v.type = QueryResult::Type::blob;
            const auto b = s.blob(i);
            v.bytes.assign(b.begin(), b.end());
            break;
          }
          default: break;
        }
        bytes += v.text.size() + v.bytes.size() + sizeof v;
        row.push_back(std::move(v));
      }
      if (limits.max_bytes && bytes > limits.max_bytes)
        return Status(ErrorCode::resource_limit, "query result exceeds " + std::to_string(limits.max_bytes >> 20) +
                                                     " MiB, the memory limit (select fewer rows or columns)");
      r.rows.push_back(std::move(row));
    }
    return r;
  });
}

}  // namespace distinct
