// A thin RAII layer over the SQLite C API that turns every failure into a Failure with a
// clear Status (corruption, io_error, ...). Internal to the engine.
#pragma once

#include <sqlite3.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "util/failure.h"

namespace distinct::detail {

class Statement;

class Connection {
 public:
  // Opens `path`; `create` allows creating the file, `read_only` opens it read-only.
  Connection(const std::string& path, bool create, bool read_only);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  void exec(const std::string& sql);  // one or more statements, no results
  Statement prepare(std::string_view sql) const;
  std::int64_t last_insert_rowid() const { return sqlite3_last_insert_rowid(db_); }
  sqlite3* raw() const { return db_; }
  const std::string& path() const { return path_; }
  // Throws the Failure matching SQLite result `rc` with `what` as context.
  [[noreturn]] void fail(int rc, const std::string& what) const;
  // How long a statement waits for a lock another connection holds (seconds, may be
  // infinite), and what to call once the wait has lasted a second.
  void set_lock_timeout(double seconds, std::function<void()> on_wait);
  double lock_timeout() const { return wait_ ? wait_->timeout : 10; }
  std::function<void()> on_lock_wait() const { return wait_ ? wait_->on_wait : nullptr; }

 private:
  struct LockWait {
    double timeout = 10;
    std::function<void()> on_wait;
    std::chrono::steady_clock::time_point started;
    bool noticed = false;
  };
  static int busy(void* wait, int count);
  sqlite3* db_ = nullptr;
  std::string path_;
  std::unique_ptr<LockWait> wait_;
};

class Statement {
 public:
  Statement(const Connection& db, sqlite3_stmt* stmt) : db_(&db), stmt_(stmt) {}
  Statement(Statement&& o) noexcept : db_(o.db_), stmt_(o.stmt_) { o.stmt_ = nullptr; }
  Statement& operator=(Statement&&) = delete;
  ~Statement() { sqlite3_finalize(stmt_); }

  Statement& bind(int i, std::int64_t v);
  Statement& bind(int i, double v);
  Statement& bind(int i, std::string_view v);
  Statement& bind_blob(int i, const void* data, std::size_t size);
  Statement& bind_null(int i);
  // Steps once: true when a row is available, false when done.
  bool step();
  // Steps to completion (statements without results).
  void run() {
    while (step()) {
    }
  }
  void reset();

  int columns() const { return sqlite3_column_count(stmt_); }
  int type(int i) const { return sqlite3_column_type(stmt_, i); }
  std::int64_t integer(int i) const { return sqlite3_column_int64(stmt_, i); }
  double real(int i) const { return sqlite3_column_double(stmt_, i); }
  std::string text(int i) const;
  std::span<const unsigned char> blob(int i) const;
  const char* column_name(int i) const { return sqlite3_column_name(stmt_, i); }
  bool read_only() const { return sqlite3_stmt_readonly(stmt_) != 0; }

 private:
  const Connection* db_;
  sqlite3_stmt* stmt_;
};

// Reads the file through mmap while in scope (PRAGMA mmap_size), for reads that scan whole
// tables: SQLite then hands out pointers into the mapped pages instead of copying each page.
// Mapped pages are the file's page cache: counted in RSS, not private memory.
class ScopedMmap {
 public:
  ScopedMmap(Connection& db, bool enable);
  ~ScopedMmap();
  ScopedMmap(const ScopedMmap&) = delete;
  ScopedMmap& operator=(const ScopedMmap&) = delete;

 private:
  Connection& db_;
  bool enabled_;
};

// BEGIN IMMEDIATE on construction; ROLLBACK on destruction unless commit() was called.
class Transaction {
 public:
  explicit Transaction(Connection& db);
  ~Transaction();
  void commit();

 private:
  Connection& db_;
  bool done_ = false;
};

// Runs write() (which writes through `db`) unless another connection holds the write lock
// now, and gives up quietly if it fails for want of room, permission or the lock (io_error):
// for derived data a reader stores on the way (target sets, centroid descriptors, saliency),
// made again when missing, which a query must neither wait for nor fail on. Other failures
// pass. Returns whether it was written. The connection's lock timeout is restored either way.
template <class F>
bool try_write_derived(Connection& db, F&& write) {
  struct Restore {
    Connection& db;
    double timeout;
    std::function<void()> on_wait;
    ~Restore() { db.set_lock_timeout(timeout, std::move(on_wait)); }
  } restore{db, db.lock_timeout(), db.on_lock_wait()};
  db.set_lock_timeout(0, nullptr);
  try {
    write();
  } catch (const Failure& f) {
    if (f.status.code() != ErrorCode::io_error) throw;
    return false;
  }
  return true;
}

}  // namespace distinct::detail
