// Regression tests for the bugs found by probing the store as a hostile user would (issue 12,
// numbered as there; tests/fuzz/README.md lists each with its guard): schema versions out of
// range, concurrent writers, the read-only query surface, duplicate names, mistyped and
// identical classifications, damaged pages, waiting for the write lock.
#include <doctest/doctest.h>
#include <sqlite3.h>

#include <atomic>
#include <chrono>
#include <fstream>
#include <optional>
#include <sstream>
#include <thread>

#include "distinct/store.h"
#include "distinct/synth.h"
#include "scratch_dir.h"
#include "test_support.h"

using namespace distinct;

namespace {

using testing::file_bytes;
using testing::write_shape;


IngestOptions small() { return testing::small(4, 1); }

std::unique_ptr<Database> open_db(const std::string& path, bool create = true) {
  OpenOptions o;
  o.create = create;
  Result<std::unique_ptr<Database>> db = Database::open(path, o);
  REQUIRE_MESSAGE(db.ok(), db.status().message());
  return std::move(*db);
}


std::int64_t count(Database& db, const std::string& sql) {
  QueryResult r = db.query(sql).value();
  return std::stoll(r.rows.at(0).at(0).text);
}

// Runs SQL on `path` through a plain SQLite connection (what another program would do).
void raw_sql(const std::string& path, const std::string& sql) {
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  char* err = nullptr;
  const int rc = sqlite3_exec(db, sql.c_str(), nullptr, nullptr, &err);
  const std::string msg = err ? err : "";
  sqlite3_free(err);
  sqlite3_close(db);
  REQUIRE_MESSAGE(rc == SQLITE_OK, msg);
}

// The first column of every row of `sql` on `path`, as integers, through a plain connection.
std::vector<std::int64_t> raw_integers(const std::string& path, const std::string& sql) {
  std::vector<std::int64_t> out;
  sqlite3* db = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &db) == SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  REQUIRE(sqlite3_prepare_v2(db, sql.c_str(), -1, &st, nullptr) == SQLITE_OK);
  while (sqlite3_step(st) == SQLITE_ROW) out.push_back(sqlite3_column_int64(st, 0));
  sqlite3_finalize(st);
  sqlite3_close(db);
  return out;
}

// The damage tests' file surgery (16 KB pages): `bytes` written as the whole of `path`; a
// table's leaf pages (SQLite's dbstat, 1-based page numbers); `bytes` with one byte flipped
// inside page `page`'s cell area (not its header): damage SQLite does not see until it reads
// that page.
void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}
std::vector<std::int64_t> leaf_pages(const std::string& path, const std::string& table) {
  return raw_integers(path, "SELECT pageno FROM dbstat WHERE name = '" + table + "' AND pagetype = 'leaf'");
}
std::string with_damaged_page(std::string bytes, std::int64_t page) {
  const std::size_t at = std::size_t(page - 1) * 16384 + 7;
  bytes.at(at) = char(bytes[at] ^ 0xff);
  return bytes;
}

}  // namespace

TEST_CASE("bug 1: a schema version outside 0..latest is refused and the file left unchanged") {
  ScratchDir dir("distinct_hardening_version");
  for (int version : {-1, -2, -1000, 1 << 30}) {
    CAPTURE(version);
    const std::string path = dir / ("v" + std::to_string(version) + ".db");
    open_db(path);
    raw_sql(path, "PRAGMA journal_mode = DELETE; PRAGMA user_version = " + std::to_string(version));
    const std::string before = file_bytes(path);
    for (bool read_only : {false, true}) {
      OpenOptions o;
      o.create = !read_only;
      o.read_only = read_only;
      Result<std::unique_ptr<Database>> db = Database::open(path, o);
      REQUIRE_FALSE(db.ok());
      CHECK(db.status().message().find("schema version " + std::to_string(version)) != std::string::npos);
      CHECK(db.status().message().find("not changed") != std::string::npos);
    }
    CHECK(file_bytes(path) == before);
  }
}

TEST_CASE("bug 2: a writer that finds the parameter set or the mesh stored meanwhile uses it, losing nothing") {
  ScratchDir dir("distinct_hardening_race");
  write_shape(dir / "a.off", "sphere");
  write_shape(dir / "b.off", "torus");
  write_shape(dir / "c.off", "box");
  { std::ofstream(dir / "broken.off") << "OFF\n3 1 0\n0 0 0\n1 x 0\n"; }
  const std::string path = dir / "race.db";
  auto first = open_db(path);
  auto second = open_db(path, false);
  // The first ingest snapshots an empty database (no parameter set, no meshes); while it
  // works, the second stores b.off, creating the parameter set. Then the first writes.
  IngestOptions o1 = small();
  bool interleaved = false;
  Result<IngestReport> other = Status(ErrorCode::internal, "not run");
  o1.progress = [&](const IngestProgress& p) {
    if (interleaved || p.current.find("broken") == std::string::npos) return;
    interleaved = true;
    other = second->ingest({dir / "b.off"}, small());
  };
  Result<IngestReport> r = first->ingest({dir / "broken.off", dir / "a.off", dir / "b.off", dir / "c.off"}, o1);
  REQUIRE(interleaved);
  REQUIRE_MESSAGE(other.ok(), other.status().message());
  REQUIRE_MESSAGE(r.ok(), r.status().message());
  CHECK(other->parameter_set_created);
  CHECK_FALSE(r->parameter_set_created);
  CHECK(r->parameter_set_id == other->parameter_set_id);
  CHECK(r->added == 2);       // a, c
  CHECK(r->duplicates == 1);  // b, stored by the other ingest meanwhile
  CHECK(r->failures.size() == 1);
  CHECK(count(*first, "SELECT count(*) FROM meshes") == 3);
  CHECK(count(*first, "SELECT count(*) FROM parameter_sets") == 1);
  CHECK(count(*first, "SELECT count(*) FROM regions") == 3 * 4);
}

TEST_CASE("bug 2: two ingests of the same files at the same time both succeed and store each mesh once") {
  ScratchDir dir("distinct_hardening_concurrent");
  std::vector<std::string> files;
  for (const char* shape : {"sphere", "torus", "box", "cup", "mug"}) {
    files.push_back(dir / (std::string(shape) + ".off"));
    write_shape(files.back(), shape);
  }
  const std::string path = dir / "both.db";
  open_db(path);
  for (int round = 0; round < 3; ++round) {
    CAPTURE(round);
    if (round) {
      auto db = open_db(path, false);
      REQUIRE(db->remove({"sphere", "torus", "box", "cup", "mug"}).ok());
    }
    std::atomic<int> go{0};
    Result<IngestReport> r[2] = {Status(ErrorCode::internal, ""), Status(ErrorCode::internal, "")};
    auto run = [&](int k) {
      auto db = open_db(path, false);
      IngestOptions o = small();
      o.batch = 1;
      ++go;
      while (go < 2) std::this_thread::yield();
      r[k] = db->ingest(files, o);
    };
    std::thread t0(run, 0), t1(run, 1);
    t0.join();
    t1.join();
    for (auto& x : r) REQUIRE_MESSAGE(x.ok(), x.status().message());
    CHECK(r[0]->added + r[1]->added + r[0]->described + r[1]->described == 5);
    CHECK(r[0]->duplicates + r[1]->duplicates == 5);
    CHECK(r[0]->failures.empty());
    CHECK(r[1]->failures.empty());
    auto db = open_db(path, false);
    CHECK(count(*db, "SELECT count(*) FROM meshes") == 5);
    CHECK(count(*db, "SELECT count(*) FROM regions") == 5 * 4);
    CHECK(count(*db, "SELECT count(*) FROM parameter_sets") == 1);
  }
}

TEST_CASE("a writer waits for the write lock as long as it is held (documented), or up to its timeout") {
  ScratchDir dir("distinct_hardening_lock");
  write_shape(dir / "a.off", "sphere");
  write_shape(dir / "b.off", "torus");
  const std::string path = dir / "lock.db";
  open_db(path);
  sqlite3* holder = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &holder) == SQLITE_OK);
  REQUIRE(sqlite3_exec(holder, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr) == SQLITE_OK);
  {
    OpenOptions o;
    o.lock_timeout_seconds = 0.2;
    auto db = Database::open(path, o);
    REQUIRE(db.ok());
    Result<IngestReport> r = (*db)->ingest({dir / "a.off"}, small());
    REQUIRE_FALSE(r.ok());
    CHECK(r.status().code() == ErrorCode::io_error);
    CHECK(r.status().message().find("write lock") != std::string::npos);
  }
  // Held by another connection until the writer has waited a second and said so (however
  // long the writer took to get there), then 0.5 s more: the default waits, and succeeds.
  std::atomic<int> notices{0};
  std::thread release([&] {
    for (int i = 0; i < 600 && notices == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    sqlite3_exec(holder, "COMMIT", nullptr, nullptr, nullptr);
  });
  OpenOptions o;
  o.on_lock_wait = [&] { ++notices; };
  auto db = Database::open(path, o);
  REQUIRE(db.ok());
  const auto t0 = std::chrono::steady_clock::now();
  Result<IngestReport> r = (*db)->ingest({dir / "a.off", dir / "b.off"}, small());
  const double waited = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  release.join();
  sqlite3_close(holder);
  REQUIRE_MESSAGE(r.ok(), r.status().message());
  CHECK(r->added == 2);
  CHECK(waited >= 1.4);  // a second before the notice, half a second after it
  CHECK(notices == 1);
}

TEST_CASE("bug 3: read-only queries cannot attach files, reach fts3_tokenizer, set pragmas, or run on") {
  ScratchDir dir("distinct_hardening_query");
  const std::string path = dir / "q.db";
  open_db(path);
  // The attack of the report: an FTS3 database to attach, a tokenizer pointer, then MATCH.
  raw_sql(dir / "fts.db", "CREATE VIRTUAL TABLE t USING fts3(x); INSERT INTO t VALUES ('a b');");
  OpenOptions ro;
  ro.read_only = true;
  auto db = std::move(Database::open(path, ro).value());
  auto refused = [&](const std::string& sql, const std::string& why) {
    CAPTURE(sql);
    Result<QueryResult> r = db->query(sql);
    REQUIRE_FALSE(r.ok());
    CHECK(r.status().code() == ErrorCode::invalid_argument);
    CHECK_MESSAGE(r.status().message().find(why) != std::string::npos, r.status().message());
  };
  refused("ATTACH '" + dir / "fts.db" + "' AS f", "not allowed");
  refused("SELECT fts3_tokenizer('simple', x'4141414141414141')", "not allowed");
  refused("SELECT fts3_tokenizer('simple')", "not allowed");
  refused("SELECT load_extension('/tmp/x.so')", "not allowed");
  refused("PRAGMA user_version = 5", "not allowed");
  refused("PRAGMA writable_schema", "not allowed");
  refused("SELECT 1; SELECT 2", "more than one SQL statement");
  refused("SELECT 1; DELETE FROM meshes", "more than one SQL statement");
  refused("DELETE FROM meshes", "read-only");
  // What stays allowed: reading, read-only pragmas, trailing comments.
  CHECK(db->query("SELECT count(*) FROM meshes; -- trailing comment\n  ").ok());
  CHECK(db->query("PRAGMA table_info(meshes)").value().rows.size() > 5);
  CHECK(db->query("PRAGMA user_version").value().rows.at(0).at(0).text == std::to_string(db->schema_version()));
  CHECK(db->query("SELECT * FROM pragma_table_info('meshes')").ok());
  // Limits: time, rows.
  const std::string runaway =
      "WITH RECURSIVE c(x) AS (SELECT 1 UNION ALL SELECT x + 1 FROM c WHERE x < 1000000000) ";
  QueryLimits quick;
  quick.timeout_seconds = 0.3;
  const auto t0 = std::chrono::steady_clock::now();
  Result<QueryResult> slow = db->query(runaway + "SELECT count(*) FROM c", quick);
  CHECK(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < 5);
  REQUIRE_FALSE(slow.ok());
  CHECK(slow.status().code() == ErrorCode::resource_limit);
  CHECK(slow.status().message().find("time limit") != std::string::npos);
  QueryLimits rows;
  rows.max_rows = 1000;
  Result<QueryResult> many = db->query(runaway + "SELECT x FROM c", rows);
  REQUIRE_FALSE(many.ok());
  CHECK(many.status().message().find("1000 rows") != std::string::npos);
  QueryLimits bytes;
  bytes.max_bytes = 1 << 20;
  Result<QueryResult> big = db->query(runaway + "SELECT zeroblob(10000) FROM c", bytes);
  REQUIRE_FALSE(big.ok());
  CHECK(big.status().message().find("memory limit") != std::string::npos);
  // The connection is unchanged afterwards: the guard is removed.
  CHECK(db->query("SELECT 1").ok());
  CHECK(db->meshes().ok());
}

TEST_CASE("bug 7: removing a mesh named twice removes it once") {
  ScratchDir dir("distinct_hardening_remove");
  write_shape(dir / "1.off", "sphere");
  write_shape(dir / "2.off", "torus");
  auto db = open_db(dir / "r.db");
  REQUIRE(db->ingest({dir / "1.off", dir / "2.off"}, small()).ok());
  Result<std::size_t> n = db->remove({"1", "1"});
  REQUIRE_MESSAGE(n.ok(), n.status().message());
  CHECK(*n == 1);
  CHECK(count(*db, "SELECT count(*) FROM meshes") == 1);
  CHECK_FALSE(db->remove({"2", "nope"}).ok());  // all or nothing still
  CHECK(count(*db, "SELECT count(*) FROM meshes") == 1);
}

TEST_CASE("bug 9: a relabel into a mistyped classification is refused and an identical import changes nothing") {
  ScratchDir dir("distinct_hardening_classify");
  write_shape(dir / "s0.off", "sphere");
  write_shape(dir / "s1.off", "torus");
  write_shape(dir / "s2.off", "box");
  auto db = open_db(dir / "c.db");
  REQUIRE(db->ingest({dir / "s0.off", dir / "s1.off", dir / "s2.off"}, small()).ok());
  Classification c = parse_class_list("s0 round\ns1 round\ns2 square\nabsent9 square\n", "list.txt").value();
  Result<ClassifyReport> first = db->classify("kinds", c, "list.txt");
  REQUIRE(first.ok());
  CHECK_FALSE(first->unchanged);
  RecomputeOptions ro;
  REQUIRE(db->recompute(ro).ok());
  // Mistyped: refused, nothing created.
  Status typo = db->relabel("knids", "s0", "square");
  CHECK(typo.code() == ErrorCode::not_found);
  CHECK(typo.message().find("knids") != std::string::npos);
  CHECK(count(*db, "SELECT count(*) FROM classifications") == 1);
  CHECK(db->relabel("other", "s0", "square", true).ok());
  CHECK(count(*db, "SELECT count(*) FROM classifications") == 2);
  // The same file again, lines in another order: same version, the run stays fresh.
  Classification again = parse_class_list("absent9 square\ns2 square\ns1 round\ns0 round\n", "list.txt").value();
  Result<ClassifyReport> second = db->classify("kinds", again, "list.txt");
  REQUIRE(second.ok());
  CHECK(second->unchanged);
  CHECK(second->version == first->version);
  CHECK(second->assigned == 3);
  CHECK(second->absent == 1);
  RecomputeOptions rc = ro;
  rc.classification = "kinds";
  CHECK(db->recompute(rc).value().scores_were_fresh);
  // Moving a mesh to the class it is in changes nothing either; a real change bumps.
  CHECK(db->relabel("kinds", "s0", "round").ok());
  CHECK(db->recompute(rc).value().scores_were_fresh);
  Classification changed = parse_class_list("s0 square\ns1 round\ns2 square\n", "list.txt").value();
  Result<ClassifyReport> third = db->classify("kinds", changed, "list.txt");
  REQUIRE(third.ok());
  CHECK_FALSE(third->unchanged);
  CHECK(third->version == first->version + 1);
}

TEST_CASE("bug 10: a damaged page is reported by status and stops ingest and recompute before they write") {
  ScratchDir dir("distinct_hardening_damage");
  write_shape(dir / "a.off", "sphere");
  write_shape(dir / "b.off", "torus");
  write_shape(dir / "c.off", "box");
  const std::string path = dir / "d.db";
  {
    auto db = open_db(path);
    REQUIRE(db->ingest({dir / "a.off", dir / "b.off"}, small()).ok());
  }
  raw_sql(path, "PRAGMA journal_mode = DELETE");  // everything in the main file
  // Flip one byte inside an interior page's cell area (not the header, not page 1): the kind
  // of damage SQLite does not see until it reads that page.
  std::string bytes = file_bytes(path);
  const std::size_t page = 16384;
  REQUIRE(bytes.size() > 6 * page);
  bool found = false;
  for (std::size_t p = 2; p * page < bytes.size() && !found; ++p) {
    write_bytes(path, with_damaged_page(bytes, std::int64_t(p) + 1));
    Result<std::unique_ptr<Database>> opened = Database::open(path, {});
    if (!opened.ok()) {  // damage on a page that opening reads: reported as damage too
      CHECK(opened.status().code() == ErrorCode::corruption);
      continue;
    }
    Database* db = opened->get();
    Result<StoreStatus> st = db->status();
    if (st.ok() && st->damage.empty()) continue;
    found = true;
    if (st.ok()) CHECK(st->checked);
    Result<IngestReport> r = db->ingest({dir / "c.off"}, small());
    REQUIRE_FALSE(r.ok());
    CHECK(r.status().code() == ErrorCode::corruption);
    CHECK(r.status().message().find("nothing was written") != std::string::npos);
    // ... and true: the check (run beside describing) is awaited before the first write.
    Result<QueryResult> c = db->query("SELECT count(*) FROM meshes WHERE name = 'c'");
    if (c.ok()) CHECK(c->rows[0][0].text == "0");
    // (Recompute checks only what it writes: the next test.)
  }
  CHECK(found);
}

TEST_CASE("recompute checks the trees it writes and the freelist before writing, not the whole file") {
  ScratchDir dir("distinct_hardening_partial_check");
  write_shape(dir / "a.off", "sphere");
  write_shape(dir / "b.off", "torus");
  write_shape(dir / "c.off", "box");
  const std::string path = dir / "d.db";
  {
    auto db = open_db(path);
    REQUIRE(db->ingest({dir / "a.off", dir / "b.off", dir / "c.off"}, small()).ok());
    REQUIRE(db->relabel("k", "a", "round", true).ok());
    REQUIRE(db->relabel("k", "b", "round").ok());
    REQUIRE(db->relabel("k", "c", "square").ok());
    REQUIRE(db->recompute().ok());
    REQUIRE(db->relabel("k", "c", "round").ok());  // the next recompute rewrites scores
  }
  raw_sql(path, "PRAGMA journal_mode = DELETE");
  const std::string clean = file_bytes(path);
  // 1. A damaged page of the scores: found before anything is written, the file unchanged.
  bool found = false;
  for (const std::int64_t p : leaf_pages(path, "distinctions")) {
    write_bytes(path, with_damaged_page(clean, p));
    auto db = Database::open(path, {});
    if (!db.ok() || (*db)->status().value().damage.empty()) continue;
    found = true;
    Result<RecomputeReport> rc = (*db)->recompute();
    REQUIRE_FALSE(rc.ok());
    CHECK(rc.status().code() == ErrorCode::corruption);
    CHECK(rc.status().message().find("nothing was written") != std::string::npos);
    db->reset();
    // The run was not updated: it still has the classification version before the relabel.
    CHECK(raw_integers(path, "SELECT r.classification_version < c.version FROM distinction_runs r JOIN classifications c "
                             "ON c.id = r.classification_id") == std::vector<std::int64_t>{1});
    break;
  }
  CHECK(found);
  // 2. A damaged freelist (the header's first trunk page pointing at a page in use).
  {
    std::string copy = clean;
    const std::size_t in_use = std::size_t(leaf_pages(path, "distinctions").at(0));
    for (int k = 0; k < 4; ++k) copy[32 + std::size_t(k)] = char((in_use >> (8 * (3 - k))) & 0xff);
    copy[36] = copy[37] = copy[38] = 0;
    copy[39] = 1;
    write_bytes(path, copy);
    auto db = Database::open(path, {}).value();
    Result<RecomputeReport> rc = db->recompute();
    REQUIRE_FALSE(rc.ok());
    CHECK(rc.status().code() == ErrorCode::corruption);
    CHECK(rc.status().message().find("freelist") != std::string::npos);
  }
  // 3. Sound trees: the recompute runs (the whole-file check is status's).
  {
    write_bytes(path, clean);
    auto db = Database::open(path, {}).value();
    CHECK(db->recompute().ok());
  }
}

TEST_CASE("ingest's damage check finds a damaged page in the descriptors' tree and in every other tree it writes") {
  // The check runs as two (the descriptors' tree; every other tree but the profiles'), side
  // by side: each must stop the ingest before it writes, and a damaged profiles page must not.
  ScratchDir dir("distinct_hardening_ingest_check");
  write_shape(dir / "a.off", "sphere");
  write_shape(dir / "b.off", "torus");
  write_shape(dir / "c.off", "box");
  const std::string path = dir / "d.db";
  {
    auto db = open_db(path);
    REQUIRE(db->ingest({dir / "a.off", dir / "b.off"}, small()).ok());
    REQUIRE(db->relabel("k", "a", "round", true).ok());
    REQUIRE(db->relabel("k", "b", "square").ok());
    REQUIRE(db->recompute().ok());
  }
  raw_sql(path, "PRAGMA journal_mode = DELETE");
  const std::string clean = file_bytes(path);
  // Damages the first leaf page of `table` that the whole-file check reports; then ingests c.
  auto ingest_with_damage_in = [&](const std::string& table) -> std::optional<Status> {
    for (const std::int64_t p : leaf_pages(path, table)) {
      write_bytes(path, with_damaged_page(clean, p));
      auto db = Database::open(path, {});
      if (!db.ok() || (*db)->status().value().damage.empty()) continue;
      Result<IngestReport> r = (*db)->ingest({dir / "c.off"}, small());
      db->reset();
      const std::vector<std::int64_t> c = raw_integers(path, "SELECT count(*) FROM meshes WHERE name = 'c'");
      if (!r.ok()) CHECK(c == std::vector<std::int64_t>{0});  // nothing written
      write_bytes(path, clean);
      return r.ok() ? Status() : r.status();
    }
    write_bytes(path, clean);
    return std::nullopt;
  };
  for (const std::string table : {"descriptors", "regions", "distinctions"}) {
    CAPTURE(table);
    const std::optional<Status> st = ingest_with_damage_in(table);
    REQUIRE(st.has_value());  // a page whose damage the whole-file check sees
    CHECK(st->code() == ErrorCode::corruption);
    CHECK(st->message().find("nothing was written") != std::string::npos);
  }
  // The profiles' tree is not one ingest writes: damage there does not stop it.
  const std::optional<Status> profiles = ingest_with_damage_in("profiles");
  REQUIRE(profiles.has_value());
  CHECK(profiles->ok());
}

TEST_CASE("a stored triangle that refers past the vertices is corruption when read back, not a wild read") {
  ScratchDir dir("distinct_hardening_triangles");
  write_shape(dir / "a.off", "sphere");
  const std::string path = dir / "t.db";
  {
    auto db = open_db(path);
    REQUIRE(db->ingest({dir / "a.off"}, small()).ok());
  }
  // Triangle 0 becomes (0, 1, 2^31): what a damaged or crafted file could hold.
  raw_sql(path, "UPDATE meshes SET triangles = x'000000000100000000000080' || substr(triangles, 13)");
  auto db = open_db(path, false);
  Result<StoredMesh> m = db->mesh("a");
  REQUIRE_FALSE(m.ok());
  CHECK(m.status().code() == ErrorCode::corruption);
  CHECK(m.status().message().find("refers to vertex 2147483648") != std::string::npos);
}
