// The store: ingest (duplicates, clashes, replacement, broken files), classifications
// (.cla, plain lists, pending models, relabel), removal, staleness, read-only SQL, schema
// upgrade from a version-1 file, and clear errors on files that are not healthy databases.
#include <doctest/doctest.h>
#include <sqlite3.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "distinct/store.h"
#include "distinct/synth.h"
#include "test_support.h"

using namespace distinct;
namespace fs = std::filesystem;

namespace {

using testing::file_bytes;
using testing::write_shape;

struct TempDir {
  fs::path path;
  TempDir() {
    static int counter = 0;
    path = fs::temp_directory_path() / ("distinct_store_test_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string operator/(const std::string& name) const { return (path / name).string(); }
};


IngestOptions small() { return testing::small(4); }

std::unique_ptr<Database> create(const std::string& path) {
  OpenOptions o;
  o.create = true;
  Result<std::unique_ptr<Database>> db = Database::open(path, o);
  REQUIRE(db.ok());
  return std::move(*db);
}

std::int64_t count(Database& db, const std::string& sql) {
  QueryResult r = db.query(sql).value();
  return std::stoll(r.rows.at(0).at(0).text);
}


}  // namespace

TEST_CASE("ingest stores meshes with regions and descriptors, a broken file is reported and skipped") {
  TempDir dir;
  fs::create_directories(dir.path / "in" / "sub");
  write_shape(dir / "in/sphere.off", "sphere");
  write_shape(dir / "in/torus.off", "torus");
  write_shape(dir / "in/sub/mug.off", "mug");
  { std::ofstream(dir / "in/broken.off") << "OFF\n3 1 0\n0 0 0\n1 nope 0\n0 1 0\n3 0 1 2\n"; }
  { std::ofstream(dir / "in/readme.txt") << "not a mesh, not picked up from a directory\n"; }
  auto db = create(dir / "t.db");
  CHECK(db->schema_version() == 19);
  IngestReport r = db->ingest({dir / "in"}, small()).value();
  CHECK(r.files == 4);
  CHECK(r.added == 3);
  REQUIRE(r.failures.size() == 1);
  CHECK(r.failures[0].status.message().find("broken.off: line 4") != std::string::npos);
  const std::vector<MeshRow> meshes = db->meshes().value();
  REQUIRE(meshes.size() == 3);
  CHECK(meshes[0].name == "mug");
  CHECK(meshes[0].regions == 4);
  CHECK(count(*db, "SELECT count(*) FROM descriptors") == 3 * 4 * 2);
  CHECK(count(*db, "SELECT min(length(value)) FROM descriptors") == 512 * 4);
  CHECK(count(*db, "PRAGMA page_size") == 16384);
  // The geometry is in the file: it round-trips exactly.
  const QueryResult g = db->query("SELECT vertex_count, length(vertices), length(triangles) FROM meshes WHERE name = 'torus'").value();
  CHECK(std::stoll(g.rows[0][1].text) == 12 * std::stoll(g.rows[0][0].text));
  const StoreStatus st = db->status().value();
  CHECK(st.stale_total == 0);
  REQUIRE(st.parameter_sets.size() == 1);
  CHECK(st.parameter_sets[0].points == 4);
  CHECK(st.parameter_sets[0].scales == "[0.5,1]");
  CHECK(db->ingest({dir / "missing"}, small()).value().failures.size() == 1);
}

TEST_CASE("duplicates within one ingest are decided in input order, whatever each file takes to read") {
  // The first file is slow to read (megabytes of comments), its copy fast: the first must
  // still be the one stored and the copy the duplicate, on every run and thread count.
  TempDir dir;
  write_shape(dir / "copy.off", "sphere");
  std::string text;
  {
    std::ifstream in(dir / "copy.off");
    text.assign(std::istreambuf_iterator<char>(in), {});
  }
  {
    std::ofstream out(dir / "first.off");
    const std::size_t header = text.find('\n') + 1;
    out << text.substr(0, header);
    for (int i = 0; i < 200000; ++i) out << "# padding that takes time to read, not content\n";
    out << text.substr(header);
  }
  for (unsigned threads : {2u, 4u}) {
    auto db = create(dir / ("t" + std::to_string(threads) + ".db"));
    IngestOptions o = small();
    o.threads = threads;
    IngestReport r = db->ingest({dir / "first.off", dir / "copy.off"}, o).value();
    CHECK(r.added == 1);
    CHECK(r.duplicates == 1);
    REQUIRE(r.notes.size() == 1);
    CHECK_MESSAGE(r.notes[0].find("copy.off: same content as mesh first") != std::string::npos, r.notes[0]);
    CHECK(db->meshes().value().at(0).name == "first");
  }
}

TEST_CASE("same content is skipped, a name clash is an error unless replacing") {
  TempDir dir;
  fs::create_directories(dir.path / "a");
  fs::create_directories(dir.path / "b");
  write_shape(dir / "a/sphere.off", "sphere");
  write_shape(dir / "a/copy.off", "sphere");        // same content, other name
  write_shape(dir / "b/sphere.off", "sphere", 2.0);  // other content, same name
  auto db = create(dir / "t.db");
  IngestReport r = db->ingest({dir / "a/sphere.off", dir / "a/copy.off"}, small()).value();
  CHECK(r.added == 1);
  CHECK(r.duplicates == 1);
  CHECK(r.notes.at(0).find("same content as mesh sphere") != std::string::npos);
  r = db->ingest({dir / "a/sphere.off"}, small()).value();
  CHECK(r.duplicates == 1);
  IngestOptions keep = small();
  keep.keep_duplicates = true;
  r = db->ingest({dir / "a/copy.off"}, keep).value();
  CHECK(r.added == 1);  // benchmarks hold exact copies under other names
  CHECK(db->remove({"copy"}).value() == 1);
  r = db->ingest({dir / "b/sphere.off"}, small()).value();
  REQUIRE(r.failures.size() == 1);
  CHECK(r.failures[0].status.message().find("--replace") != std::string::npos);
  const std::string old_hash = db->meshes().value().at(0).content_hash;
  IngestOptions replace = small();
  replace.replace = true;
  r = db->ingest({dir / "b/sphere.off"}, replace).value();
  CHECK(r.replaced == 1);
  const MeshRow m = db->meshes().value().at(0);
  CHECK(m.content_hash != old_hash);
  CHECK(m.regions == 4);
  CHECK(m.radius_max == doctest::Approx(2.0).epsilon(0.01));
}

TEST_CASE("a new parameter set describes stored meshes, replacing a mesh makes its other descriptors stale") {
  TempDir dir;
  write_shape(dir / "sphere.off", "sphere");
  write_shape(dir / "box.off", "box");
  auto db = create(dir / "t.db");
  db->ingest({dir / "sphere.off", dir / "box.off"}, small()).value();
  IngestOptions other = small();
  other.points = 6;
  IngestReport r = db->ingest({dir / "box.off"}, other).value();
  CHECK(r.described == 1);
  StoreStatus st = db->status().value();
  CHECK(st.parameter_sets.size() == 2);
  REQUIRE(st.stale_total == 1);  // sphere has no 6-point descriptors
  CHECK(st.stale[0].mesh == "sphere");
  CHECK(st.stale[0].reason == "missing");
  write_shape(dir / "box.off", "box", 3.0);
  IngestOptions replace = small();
  replace.replace = true;
  CHECK(db->ingest({dir / "box.off"}, replace).value().replaced == 1);
  st = db->status().value();
  CHECK(st.stale_total == 2);  // sphere missing, box's 6-point descriptors from the old content
  bool changed = false;
  for (const StaleRow& s : st.stale) changed |= s.mesh == "box" && s.reason == "mesh changed";
  CHECK(changed);
}

TEST_CASE("classifications: .cla hierarchy, absent models pending until ingested, plain lists, relabel") {
  TempDir dir;
  write_shape(dir / "m1.off", "sphere");
  write_shape(dir / "m2.off", "torus");
  write_shape(dir / "m3.off", "mug");
  auto db = create(dir / "t.db");
  db->ingest({dir / "m1.off", dir / "m2.off"}, small()).value();
  const Classification cla =
      parse_cla("PSB 1\n3 3\nround 0 0\nball round 1\n1\nring round 2\n2\n3\n", "t.cla").value();
  ClassifyReport r = db->classify("shapes", cla, "t.cla").value();
  CHECK(r.classes == 3);
  CHECK(r.assigned == 2);  // ids 1, 2 match meshes m1, m2 (PSB naming)
  CHECK(r.absent == 1);
  CHECK(r.version == 1);
  std::vector<ClassRow> classes = db->classes("shapes").value();
  REQUIRE(classes.size() == 3);
  CHECK(classes[1].name == "ball");
  CHECK(classes[1].parent == "round");
  CHECK(classes[2].members == 1);
  // m3 arrives later and joins its class.
  db->ingest({dir / "m3.off"}, small()).value();
  classes = db->classes("shapes").value();
  CHECK(classes[2].members == 2);
  CHECK(db->status().value().classification_rows.at(0).version == 2);
  CHECK(count(*db, "SELECT count(*) FROM pending_memberships") == 0);
  // A plain list, then a relabel.
  const Classification list = parse_class_list("# mesh class\nm1 a\nm2 b\nm3 a\n", "l.txt").value();
  r = db->classify("plain", list).value();
  CHECK(r.assigned == 3);
  REQUIRE(db->relabel("plain", "m3", "c").ok());
  CHECK(count(*db, "SELECT count(*) FROM mesh_classes WHERE classification = 'plain' AND class = 'c'") == 1);
  CHECK(db->relabel("plain", "nope", "c").code() == ErrorCode::not_found);
  CHECK(db->classes("nope").status().code() == ErrorCode::not_found);
  // Re-importing replaces the contents and bumps the version.
  r = db->classify("plain", parse_class_list("m1 x\n", "l2.txt").value()).value();
  CHECK(r.version > 1);
  CHECK(db->classes("plain").value().size() == 1);
  CHECK_FALSE(parse_class_list("m1 a b\n", "bad.txt").ok());
  CHECK_FALSE(parse_class_list("m1 a\nm1 b\n", "dup.txt").ok());
}

TEST_CASE("remove deletes a mesh with everything derived from it, all or nothing") {
  TempDir dir;
  write_shape(dir / "a.off", "sphere");
  write_shape(dir / "b.off", "torus");
  auto db = create(dir / "t.db");
  db->ingest({dir / "a.off", dir / "b.off"}, small()).value();
  CHECK(db->remove({"a", "zzz"}).status().code() == ErrorCode::not_found);
  CHECK(db->meshes().value().size() == 2);
  CHECK(db->remove({"a"}).value() == 1);
  CHECK(db->meshes().value().size() == 1);
  CHECK(count(*db, "SELECT count(*) FROM regions") == 4);
  CHECK(count(*db, "SELECT count(*) FROM descriptors") == 8);
  CHECK(count(*db, "SELECT count(*) FROM descriptor_runs") == 1);
}

TEST_CASE("SQL access is read-only and the views work") {
  TempDir dir;
  write_shape(dir / "a.off", "sphere");
  auto db = create(dir / "t.db");
  db->ingest({dir / "a.off"}, small()).value();
  CHECK(db->query("DELETE FROM meshes").status().code() == ErrorCode::invalid_argument);
  CHECK(db->query("SELEC nonsense").status().code() == ErrorCode::invalid_argument);
  CHECK(count(*db, "SELECT count(*) FROM region_descriptors WHERE mesh = 'a' AND scale = 0.5") == 4);
  CHECK(count(*db, "SELECT count(*) FROM stale_descriptors") == 0);
  // Numbers come back as values too, not only as SQLite's text (15 digits for a real).
  const QueryResult q = db->query("SELECT 0.1 + 0.2, 9007199254740993, 1.0 / 3").value();
  REQUIRE(q.rows.size() == 1);
  CHECK(q.rows[0][0].type == QueryResult::Type::real);
  CHECK(q.rows[0][0].real == 0.1 + 0.2);
  CHECK(q.rows[0][0].text == "0.3");
  CHECK(q.rows[0][1].integer == 9007199254740993LL);
  CHECK(q.rows[0][2].real == 1.0 / 3);
}

TEST_CASE("a version-1 database upgrades, reads and writes") {
  TempDir dir;
  const std::string path = dir / "v1.db";
  {
    sqlite3* raw = nullptr;
    REQUIRE(sqlite3_open(path.c_str(), &raw) == SQLITE_OK);
    REQUIRE(sqlite3_exec(raw, file_bytes(DISTINCT_TEST_FIXTURES "/schema_v1.sql").c_str(), nullptr, nullptr, nullptr) ==
            SQLITE_OK);
    sqlite3_close(raw);
  }
  OpenOptions ro;
  ro.read_only = true;
  CHECK(Database::open(path, ro).status().code() == ErrorCode::not_supported);  // read-only: no upgrade
  auto db = Database::open(path).value();
  CHECK(db->schema_version() == 19);
  CHECK(count(*db, "SELECT count(*) FROM schema_migrations") == 19);
  const std::vector<MeshRow> meshes = db->meshes().value();
  REQUIRE(meshes.size() == 1);
  CHECK(meshes[0].name == "tetra");
  CHECK(db->classes("shapes").value().size() == 2);
  // The pending model 'cube' joins class 'solid' when ingested; a new mesh gets descriptors.
  write_shape(dir / "cube.off", "box");
  IngestReport r = db->ingest({dir / "cube.off"}, small()).value();
  CHECK(r.added == 1);
  CHECK(count(*db, "SELECT count(*) FROM mesh_classes WHERE mesh = 'cube' AND class = 'solid'") == 1);
  CHECK(db->status().value().stale_total == 1);  // tetra has no descriptors yet
  // Reopening applies nothing more.
  db.reset();
  CHECK(Database::open(path).value()->schema_version() == 19);
}

TEST_CASE("schema 13's descriptors (keyed by region, then scale) keep every value through the upgrade to 14's scale-major key") {
  TempDir dir;
  const std::string path = dir / "v13.db";
  for (const char* shape : {"box", "torus", "sphere"}) write_shape(dir / (std::string(shape) + ".off"), shape);
  const std::string dump_sql = "SELECT group_concat(region_id || ':' || scale_index || ':' || hex(value), ',') FROM "
                               "(SELECT * FROM descriptors ORDER BY region_id, scale_index)";
  std::string before;
  {
    auto db = create(path);
    db->ingest({dir / "box.off", dir / "torus.off", dir / "sphere.off"}, small()).value();
    before = db->query(dump_sql).value().rows[0][0].text;
  }
  REQUIRE(before.size() > 1000);
  {  // Back to version 13's table: keyed (region_id, scale_index), no index.
    sqlite3* raw = nullptr;
    REQUIRE(sqlite3_open(path.c_str(), &raw) == SQLITE_OK);
    const char* downgrade = R"(
      DROP TRIGGER regions_keep_indexed_descriptors;
      DROP VIEW region_descriptors;
      CREATE TABLE d13 (region_id INTEGER NOT NULL REFERENCES regions(id) ON DELETE CASCADE, scale_index INTEGER NOT NULL,
        value BLOB NOT NULL, PRIMARY KEY (region_id, scale_index)) WITHOUT ROWID;
      INSERT INTO d13 SELECT region_id, scale_index, value FROM descriptors;
      DROP TABLE descriptors;
      ALTER TABLE d13 RENAME TO descriptors;
      CREATE TRIGGER regions_keep_indexed_descriptors BEFORE DELETE ON regions BEGIN
        INSERT INTO ann_removed_points (parameter_set_id, scale_index, region_id, value)
        SELECT OLD.parameter_set_id, d.scale_index, OLD.id, d.value FROM descriptors d
        JOIN ann_indexes a ON a.parameter_set_id = OLD.parameter_set_id AND a.scale_index = d.scale_index
        WHERE d.region_id = OLD.id;
      END;
      DROP TABLE run_mate_keys;
      DROP TABLE run_ranks;
      CREATE TABLE run_ranks (run_id INTEGER NOT NULL, mesh_id INTEGER NOT NULL, scale_index INTEGER NOT NULL,
        ranks BLOB NOT NULL, PRIMARY KEY (run_id, mesh_id, scale_index)) WITHOUT ROWID;
      DROP TABLE projection_training;
      DROP TABLE projections;
      DROP TABLE removed_descriptors;
      DELETE FROM schema_migrations WHERE version >= 14;
      PRAGMA user_version = 13;)";
    REQUIRE(sqlite3_exec(raw, downgrade, nullptr, nullptr, nullptr) == SQLITE_OK);
    sqlite3_close(raw);
  }
  auto db = Database::open(path).value();
  CHECK(db->schema_version() == 19);
  CHECK(db->query(dump_sql).value().rows[0][0].text == before);
  // The table is scanned in key order: every row of scale 0 before any of scale 1.
  const QueryResult order = db->query("SELECT scale_index, length(value) FROM descriptors").value();
  for (std::size_t i = 1; i < order.rows.size(); ++i) CHECK(order.rows[i - 1][0].text <= order.rows[i][0].text);
  CHECK(count(*db, "SELECT count(*) FROM sqlite_master WHERE name = 'descriptors_by_region'") == 1);
  CHECK(count(*db, "SELECT count(*) FROM region_descriptors") == count(*db, "SELECT count(*) FROM descriptors"));
  // A removed mesh's descriptors go with its regions (the cascade, through the new index).
  const std::int64_t all = count(*db, "SELECT count(*) FROM descriptors");
  CHECK(db->remove({"torus"}).value() == 1);
  CHECK(count(*db, "SELECT count(*) FROM descriptors") == all * 2 / 3);
  CHECK(count(*db, "SELECT count(*) FROM descriptors d LEFT JOIN regions r ON r.id = d.region_id WHERE r.id IS NULL") == 0);
}

TEST_CASE("files that are not healthy databases give clear errors and are not damaged further") {
  TempDir dir;
  CHECK(Database::open(dir / "none.db").status().code() == ErrorCode::not_found);
  CHECK(Database::open(dir.path.string()).status().code() == ErrorCode::invalid_argument);

  { std::ofstream(dir / "text.db") << "this is not a database, just text that is long enough to matter....\n"; }
  Result<std::unique_ptr<Database>> r = Database::open(dir / "text.db");
  CHECK(r.status().code() == ErrorCode::corruption);
  CHECK(r.status().message().find("text.db") != std::string::npos);

  // An SQLite file of some other application.
  {
    sqlite3* raw = nullptr;
    sqlite3_open((dir / "other.db").c_str(), &raw);
    sqlite3_exec(raw, "CREATE TABLE t(x)", nullptr, nullptr, nullptr);
    sqlite3_close(raw);
  }
  CHECK(Database::open(dir / "other.db").status().code() == ErrorCode::corruption);

  // A newer schema is refused and the file left byte for byte as it was.
  write_shape(dir / "a.off", "sphere");
  {
    auto db = create(dir / "new.db");
    db->ingest({dir / "a.off"}, small()).value();
  }
  {
    sqlite3* raw = nullptr;
    sqlite3_open((dir / "new.db").c_str(), &raw);
    sqlite3_exec(raw, "PRAGMA journal_mode = DELETE; PRAGMA user_version = 99", nullptr, nullptr, nullptr);
    sqlite3_close(raw);
  }
  const std::string before = file_bytes(dir / "new.db");
  r = Database::open(dir / "new.db");
  CHECK(r.status().code() == ErrorCode::not_supported);
  CHECK(r.status().message().find("newer") != std::string::npos);
  CHECK(file_bytes(dir / "new.db") == before);

  // A truncated database: opening or reading reports corruption, never crashes.
  {
    auto db = create(dir / "cut.db");
    db->ingest({dir / "a.off"}, small()).value();
  }  // closing the last connection checkpoints the WAL into the main file
  {
    const std::string bytes = file_bytes(dir / "cut.db");
    fs::remove(dir / "cut.db-wal");
    fs::remove(dir / "cut.db-shm");
    std::ofstream(dir / "cut.db", std::ios::binary | std::ios::trunc).write(bytes.data(), std::streamsize(bytes.size() / 3));
  }
  r = Database::open(dir / "cut.db");
  if (r.ok()) {
    const Result<std::vector<MeshRow>> rows = (*r)->meshes();
    const Result<QueryResult> check = (*r)->query("PRAGMA integrity_check");
    CHECK((!rows.ok() || !check.ok() || check->rows.at(0).at(0).text != "ok"));
  } else {
    CHECK(r.status().code() == ErrorCode::corruption);
  }
}

TEST_CASE("a full disk fails the ingest cleanly and keeps every committed mesh") {
  TempDir dir;
  for (const char* s : {"sphere", "torus", "box", "mug", "cup"}) write_shape(dir / (std::string(s) + ".off"), s);
  {
    auto db = create(dir / "full.db");
    db->ingest({dir / "sphere.off"}, small()).value();
  }
  const std::int64_t pages = [&] {
    auto db = Database::open(dir / "full.db").value();
    return count(*db, "PRAGMA page_count");
  }();
  OpenOptions o;
  o.max_pages = pages + 4;  // 64 KiB more: room for a mesh or so, not four
  auto db = Database::open(dir / "full.db", o).value();
  IngestOptions one = small();
  one.batch = 1;
  Result<IngestReport> r = db->ingest({dir.path.string()}, one);
  REQUIRE_FALSE(r.ok());
  CHECK(r.status().code() == ErrorCode::io_error);
  CHECK(r.status().message().find("full") != std::string::npos);
  db.reset();
  auto again = Database::open(dir / "full.db").value();
  CHECK(again->query("PRAGMA integrity_check").value().rows.at(0).at(0).text == "ok");
  const std::vector<MeshRow> kept = again->meshes().value();
  CHECK(kept.size() >= 1);
  CHECK(kept.size() < 5);
  for (const MeshRow& m : kept) CHECK(m.regions == 4);  // every committed mesh is complete
  CHECK(count(*again, "SELECT count(*) FROM descriptors") == std::int64_t(kept.size()) * 8);
}
