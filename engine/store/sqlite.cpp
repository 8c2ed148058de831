// SQLite RAII wrapper: result codes mapped to distinct's error codes with clear messages.
#include "store/sqlite.h"

#include <cstdio>
#include <cstring>
#include <filesystem>

#include <mutex>
#include <vector>

#include "store/hooks.h"
#include "util/failure.h"

namespace distinct::detail {
namespace {

std::mutex& hooks_mutex() {
  static std::mutex m;
  return m;
}
std::vector<ConnectionHook>& hooks() {
  static std::vector<ConnectionHook> h;
  return h;
}

}  // namespace

bool add_connection_hook(ConnectionHook hook) {
  std::lock_guard lock(hooks_mutex());
  hooks().push_back(hook);
  return true;
}

void Connection::fail(int rc, const std::string& what) const {
  std::string detail = db_ ? sqlite3_errmsg(db_) : sqlite3_errstr(rc);
  // For I/O errors the operating system's reason (ENOSPC, EFBIG, EIO) says what to do.
  if (db_ && ((rc & 0xff) == SQLITE_IOERR || (rc & 0xff) == SQLITE_FULL || (rc & 0xff) == SQLITE_CANTOPEN))
    if (const int err = sqlite3_system_errno(db_); err != 0) detail += std::string(": ") + std::strerror(err);
  const std::string msg = path_ + ": " + what + ": " + detail;
  switch (rc & 0xff) {
    case SQLITE_NOTADB:
    case SQLITE_CORRUPT:
      detail::fail(ErrorCode::corruption, path_ + ": not a distinct database, or damaged (" + detail + ")");
    case SQLITE_FULL: detail::fail(ErrorCode::io_error, path_ + ": " + what + ": disk or database full");
    case SQLITE_READONLY: detail::fail(ErrorCode::io_error, path_ + ": " + what + ": database is read-only (" + detail + ")");
    case SQLITE_CANTOPEN: detail::fail(ErrorCode::io_error, path_ + ": cannot open (" + detail + ")");
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      detail::fail(ErrorCode::io_error, msg + " (another process holds the write lock; the wait for it timed out)");
    case SQLITE_IOERR:
    case SQLITE_PERM: detail::fail(ErrorCode::io_error, msg);
    case SQLITE_ERROR:
    case SQLITE_RANGE:
    case SQLITE_MISMATCH:
    case SQLITE_CONSTRAINT:
    case SQLITE_TOOBIG: detail::fail(ErrorCode::invalid_argument, msg);
    default: detail::fail(ErrorCode::internal, msg);
  }
}

namespace {

sqlite3* open_handle(const std::string& name, int flags, std::string& why) {
  sqlite3* db = nullptr;
  const int rc = sqlite3_open_v2(name.c_str(), &db, flags, nullptr);
  if (rc == SQLITE_OK) return db;
  why = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
  sqlite3_close_v2(db);
  return nullptr;
}

// A file: URI for `path` (RFC 3986 escapes for the characters URIs give a meaning to).
std::string file_uri(const std::string& path) {
  std::string uri = "file:";
  for (char c : path) {
    if (c == '%' || c == '?' || c == '#') {
      char buf[4];
      std::snprintf(buf, sizeof buf, "%%%02X", unsigned(static_cast<unsigned char>(c)));
      uri += buf;
    } else {
      uri += c;
    }
  }
  return uri;
}

}  // namespace

Connection::Connection(const std::string& path, bool create, bool read_only) : path_(path) {
  int flags = read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE;
  if (create && !read_only) flags |= SQLITE_OPEN_CREATE;
  flags |= SQLITE_OPEN_NOMUTEX;
  std::string why;
  db_ = open_handle(path, flags, why);
  if (!db_) detail::fail(ErrorCode::io_error, path + ": cannot open database (" + why + ")");
  if (read_only) {
    // A WAL database needs its -shm file to be read; SQLite cannot create one in a directory
    // this user may not write (https://sqlite.org/wal.html#readonly). With no -wal file no
    // writer has the database open and every committed transaction is in the main file, so
    // it is opened immutable (no locks, no -shm). With a -wal file present, it cannot be read
    // safely: say so.
    const int rc = sqlite3_exec(db_, "SELECT count(*) FROM sqlite_master", nullptr, nullptr, nullptr);
    const int primary = rc & 0xff;
    if (primary == SQLITE_READONLY || primary == SQLITE_CANTOPEN) {
      sqlite3_close_v2(db_);
      db_ = nullptr;
      std::error_code ec;
      const bool wal = std::filesystem::exists(path + "-wal", ec) && std::filesystem::file_size(path + "-wal", ec) > 0;
      if (wal)
        detail::fail(ErrorCode::io_error,
                     path + ": cannot be read: it has a write-ahead log (" + path +
                         "-wal) that SQLite needs a -shm file to read, and this user cannot create one in its "
                         "directory; give write access to the directory, or have a writer of the database run "
                         "any distinct command on it so the log is folded into the file");
      db_ = open_handle(file_uri(path) + "?immutable=1", flags | SQLITE_OPEN_URI, why);
      if (!db_) detail::fail(ErrorCode::io_error, path + ": cannot open database (" + why + ")");
    }
  }
  sqlite3_extended_result_codes(db_, 1);
  set_lock_timeout(10, nullptr);
  // Defence in depth (Database::query's authorizer is the first line): the engine never
  // attaches a database nor registers a tokenizer, so neither is possible on its connections,
  // and DEFENSIVE refuses writes that corrupt the file (writable_schema and the like).
  sqlite3_db_config(db_, SQLITE_DBCONFIG_ENABLE_FTS3_TOKENIZER, 0, nullptr);
  sqlite3_db_config(db_, SQLITE_DBCONFIG_DEFENSIVE, 1, nullptr);
  sqlite3_limit(db_, SQLITE_LIMIT_ATTACHED, 0);
  // The hooks (store/hooks.h): the SQL functions, for Database::query and `distinct sql`.
  std::vector<ConnectionHook> run;
  {
    std::lock_guard lock(hooks_mutex());
    run = hooks();
  }
  for (ConnectionHook hook : run) {
    char* error = nullptr;
    if (hook(db_, &error) != SQLITE_OK) {
      const std::string message = error ? error : "unknown error";
      sqlite3_free(error);
      sqlite3_close_v2(db_);
      db_ = nullptr;
      detail::fail(ErrorCode::internal, path + ": " + message);
    }
  }
}

Connection::~Connection() { sqlite3_close_v2(db_); }

// SQLite's busy handler: called with count = 0, 1, ... while a lock is held elsewhere;
// returning 0 gives up (SQLITE_BUSY). Sleeps grow from 1 ms to 100 ms, as SQLite's own
// sqlite3_busy_timeout does, but the limit may be infinite and a long wait is announced.
int Connection::busy(void* p, int count) {
  auto* w = static_cast<LockWait*>(p);
  const auto now = std::chrono::steady_clock::now();
  if (count == 0) {
    w->started = now;
    w->noticed = false;
  }
  const double waited = std::chrono::duration<double>(now - w->started).count();
  if (waited >= w->timeout) return 0;
  if (waited >= 1 && !w->noticed) {
    w->noticed = true;
    if (w->on_wait) w->on_wait();
  }
  static constexpr int delays[] = {1, 2, 5, 10, 15, 20, 25, 25, 25, 50, 50, 100};
  const int ms = count < int(std::size(delays)) ? delays[count] : 100;
  sqlite3_sleep(ms);
  return 1;
}

void Connection::set_lock_timeout(double seconds, std::function<void()> on_wait) {
  if (!wait_) wait_ = std::make_unique<LockWait>();
  wait_->timeout = seconds;
  wait_->on_wait = std::move(on_wait);
  sqlite3_busy_handler(db_, &Connection::busy, wait_.get());
}

void Connection::exec(const std::string& sql) {
  char* err = nullptr;
  const int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err);
  sqlite3_free(err);
  if (rc != SQLITE_OK) fail(rc, "executing SQL");
}

Statement Connection::prepare(std::string_view sql) const {
  sqlite3_stmt* stmt = nullptr;
  const int rc = sqlite3_prepare_v2(db_, sql.data(), int(sql.size()), &stmt, nullptr);
  if (rc != SQLITE_OK) {
    sqlite3_finalize(stmt);
    fail(rc, "preparing SQL");
  }
  if (!stmt) detail::fail(ErrorCode::invalid_argument, "empty SQL statement");
  return Statement(*this, stmt);
}

Statement& Statement::bind(int i, std::int64_t v) {
  if (int rc = sqlite3_bind_int64(stmt_, i, v); rc != SQLITE_OK) db_->fail(rc, "binding");
  return *this;
}
Statement& Statement::bind(int i, double v) {
  if (int rc = sqlite3_bind_double(stmt_, i, v); rc != SQLITE_OK) db_->fail(rc, "binding");
  return *this;
}
Statement& Statement::bind(int i, std::string_view v) {
  if (int rc = sqlite3_bind_text(stmt_, i, v.data(), int(v.size()), SQLITE_TRANSIENT); rc != SQLITE_OK)
    db_->fail(rc, "binding");
  return *this;
}
Statement& Statement::bind_blob(int i, const void* data, std::size_t size) {
  if (int rc = sqlite3_bind_blob64(stmt_, i, data, size, SQLITE_TRANSIENT); rc != SQLITE_OK) db_->fail(rc, "binding");
  return *this;
}
Statement& Statement::bind_null(int i) {
  if (int rc = sqlite3_bind_null(stmt_, i); rc != SQLITE_OK) db_->fail(rc, "binding");
  return *this;
}

bool Statement::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  db_->fail(rc, "running SQL");
}

void Statement::reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
}

std::string Statement::text(int i) const {
  const unsigned char* p = sqlite3_column_text(stmt_, i);
  return p ? std::string(reinterpret_cast<const char*>(p), std::size_t(sqlite3_column_bytes(stmt_, i))) : std::string();
}

std::span<const unsigned char> Statement::blob(int i) const {
  const void* p = sqlite3_column_blob(stmt_, i);
  return {static_cast<const unsigned char*>(p), std::size_t(sqlite3_column_bytes(stmt_, i))};
}

Transaction::Transaction(Connection& db) : db_(db) { db_.exec("BEGIN IMMEDIATE"); }

Transaction::~Transaction() {
  if (!done_) sqlite3_exec(db_.raw(), "ROLLBACK", nullptr, nullptr, nullptr);
}

void Transaction::commit() {
  db_.exec("COMMIT");
  done_ = true;
}

ScopedMmap::ScopedMmap(Connection& db, bool enable) : db_(db), enabled_(enable) {
  if (enabled_) db_.exec("PRAGMA mmap_size = 2147418112");
}

ScopedMmap::~ScopedMmap() {
  if (!enabled_) return;
  try {
    db_.exec("PRAGMA mmap_size = 0");
  } catch (...) {  // the connection stays usable without mmap's reset; nothing to report
  }
}

}  // namespace distinct::detail
