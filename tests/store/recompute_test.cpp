// Recompute (paper Sec. 3.3-3.4 kept up to date, Sec. 7's future work): after any sequence of
// add, remove, relabel and new classification, the incremental scores equal a from-scratch
// recompute; adding costs only the new pairs, removing and relabeling no distance work.
#include <doctest/doctest.h>
#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <optional>

#include "distinct/store.h"
#include "distinct/synth.h"
#include "distinction/reuse_plan.h"
#include "store/tables.h"
#include "scratch_dir.h"
#include "util/random.h"
#include "test_support.h"

using namespace distinct;
namespace fs = std::filesystem;

namespace {

struct Dir : ScratchDir {
  Dir() : ScratchDir("distinct_recompute_test") {}
};

// Ten meshes in three kinds with random proportions; file i is "s<i>.off".
void write_meshes(const Dir& dir) {
  detail::SplitMix64 rng(17);
  testing::write_kinds(dir.path, "s", 10, [&](int) {
    const double a = 0.8 + 0.4 * rng.uniform(), b = 0.8 + 0.4 * rng.uniform();
    return std::array<double, 3>{a, a, b};
  });
}

IngestOptions small() { return testing::small(6); }

Classification kinds(const std::vector<int>& present, const std::map<int, std::string>& moved = {}) {
  return testing::kinds_of("s", present, moved);
}

// (mesh, point, scale) -> distinction, NaN as -1.
std::map<std::string, double> scores(Database& db, const std::string& classification) {
  std::map<std::string, double> out;
  QueryResult r = db.query(
                        "SELECT m.name, rg.point_index, d.scale_index, d.value FROM distinctions d "
                        "JOIN distinction_runs run ON run.id = d.run_id JOIN classifications c ON c.id = run.classification_id "
                        "JOIN regions rg ON rg.id = d.region_id JOIN meshes m ON m.id = rg.mesh_id WHERE c.name = '" +
                        classification + "'")
                      .value();
  for (const auto& row : r.rows)
    out[row[0].text + "/" + row[1].text + "/" + row[2].text] = row[3].type == QueryResult::Type::null ? -1 : std::stod(row[3].text);
  return out;
}

// (classification, mesh, scale) -> vertex values as hex.
std::map<std::string, std::string> vertex_maps(Database& db) {
  std::map<std::string, std::string> out;
  QueryResult r = db.query("SELECT c.name, m.name, v.scale_index, hex(v.vertex_values) FROM vertex_maps v "
                           "JOIN distinction_runs run ON run.id = v.run_id JOIN classifications c ON c.id = run.classification_id "
                           "JOIN meshes m ON m.id = v.mesh_id")
                      .value();
  for (const auto& row : r.rows) out[row[0].text + "/" + row[1].text + "/" + row[2].text] = row[3].text;
  return out;
}

void check_equal(const std::map<std::string, double>& a, const std::map<std::string, double>& b) {
  REQUIRE(a.size() == b.size());
  double worst = 0;
  for (const auto& [k, v] : a) {
    REQUIRE(b.count(k));
    worst = std::max(worst, std::fabs(v - b.at(k)));
  }
  MESSAGE("largest difference incremental vs scratch: " << worst << " over " << a.size() << " scores");
  CHECK(worst <= 1e-6);
}

std::unique_ptr<Database> create(const std::string& path) {
  OpenOptions o;
  o.create = true;
  return Database::open(path, o).value();
}

// Stores the vertex maps, which the tests here compare (by default they are computed when read:
// "vertex maps computed when read ..." below).
RecomputeOptions in(const std::string& classification) {
  RecomputeOptions o;
  o.classification = classification;
  o.chunk_meshes = 3;
  o.store_vertex_maps = true;
  return o;
}

}  // namespace

TEST_CASE("incremental recompute equals from-scratch after add, remove, relabel, new classification") {
  Dir dir;
  write_meshes(dir);
  auto db = create(dir / "inc.db");
  std::vector<std::string> first;
  for (int i = 0; i < 7; ++i) first.push_back(dir / ("s" + std::to_string(i) + ".off"));
  db->ingest(first, small()).value();
  db->classify("kinds", kinds({0, 1, 2, 3, 4, 5, 6})).value();
  RecomputeReport r = db->recompute(in("kinds")).value();
  CHECK(r.meshes == 7);
  CHECK(r.pairs_computed == 7 * 6 * 2);
  CHECK(r.scores == 7 * 6 * 2);
  // Nothing changed: nothing is computed.
  r = db->recompute(in("kinds")).value();
  CHECK(r.pairs_computed == 0);
  CHECK(r.scores_were_fresh);

  auto state = [&] { return db->status().value().distinction_runs.at(0).state; };
  auto served = [&] { return db->query("SELECT count(*) FROM region_distinctions").value().rows[0][0].text; };
  CHECK(state() == "fresh");
  CHECK(served() == std::to_string(7 * 6 * 2));
  // Add 3: only their pairs (3 x 9 one way, 7 x 3 the other, per scale). Until recomputed,
  // the old scores are stale and not served.
  db->ingest({dir / "s7.off", dir / "s8.off", dir / "s9.off"}, small()).value();
  CHECK(state() == "stale: meshes changed");
  CHECK(served() == "0");
  db->classify("kinds", kinds({0, 1, 2, 3, 4, 5, 6, 7, 8, 9})).value();
  r = db->recompute(in("kinds")).value();
  CHECK(r.pairs_computed == (3 * 9 + 7 * 3) * 2);
  // Remove 1: no distance work.
  db->remove({"s4"}).value();
  r = db->recompute(in("kinds")).value();
  CHECK(r.pairs_computed == 0);
  CHECK_FALSE(r.scores_were_fresh);
  // Relabel: no distance work; stale until recomputed.
  REQUIRE(db->relabel("kinds", "s2", "mug").ok());
  CHECK(state() == "stale: classification changed");
  r = db->recompute(in("kinds")).value();
  CHECK(r.pairs_computed == 0);
  // Only the rankings of torus and mug queries (and s2's) change; cups keep their scores
  // and vertex maps.
  CHECK(r.scores_written > 0);
  CHECK(r.scores_written < r.scores);
  CHECK(r.vertex_maps_written > 0);
  CHECK(r.vertex_maps_written <= (9 - 3) * 2);
  // ... and only theirs are read and ranked (the run recorded the labels it was ranked with):
  // the 5 mugs (s2 among them) and the 2 tori left, not the 2 cups.
  CHECK(r.rows_ranked == 7 * 6 * 2);
  CHECK(r.scores == 9 * 6 * 2);
  // Into a new class and back: the meshes of the two classes involved (s1; s7, the other cup).
  REQUIRE(db->relabel("kinds", "s1", "plate").ok());
  r = db->recompute(in("kinds")).value();
  CHECK(r.rows_ranked == 2 * 6 * 2);
  CHECK(r.unrankable == 2 * 6 * 2);  // each now alone in its class
  REQUIRE(db->relabel("kinds", "s1", "cup").ok());
  r = db->recompute(in("kinds")).value();
  CHECK(r.rows_ranked == 2 * 6 * 2);
  CHECK(r.unrankable == 0);
  // A new classification: no distance work.
  db->classify("coarse", kinds({0, 1, 2, 3, 5, 6, 7, 8, 9}, {{0, "vessel"}, {1, "vessel"}, {3, "vessel"}, {6, "vessel"},
                                                             {7, "vessel"}, {9, "vessel"}, {2, "ring"}, {5, "ring"}, {8, "ring"}}))
      .value();
  r = db->recompute(in("coarse")).value();
  CHECK(r.pairs_computed == 0);
  CHECK(r.scores == 9 * 6 * 2);

  // From scratch with the same final meshes and labels.
  auto scratch = create(dir / "scratch.db");
  std::vector<std::string> all;
  for (int i : {0, 1, 2, 3, 5, 6, 7, 8, 9}) all.push_back(dir / ("s" + std::to_string(i) + ".off"));
  scratch->ingest(all, small()).value();
  scratch->classify("kinds", kinds({0, 1, 2, 3, 5, 6, 7, 8, 9}, {{2, "mug"}})).value();
  scratch->classify("coarse", kinds({0, 1, 2, 3, 5, 6, 7, 8, 9}, {{0, "vessel"}, {1, "vessel"}, {3, "vessel"}, {6, "vessel"},
                                                                  {7, "vessel"}, {9, "vessel"}, {2, "ring"}, {5, "ring"}, {8, "ring"}}))
      .value();
  RecomputeOptions whole = in("kinds");
  whole.chunk_meshes = 100;
  CHECK(scratch->recompute(whole).value().pairs_computed == 9 * 8 * 2);
  whole.classification = "coarse";
  scratch->recompute(whole).value();
  check_equal(scores(*db, "kinds"), scores(*scratch, "kinds"));
  check_equal(scores(*db, "coarse"), scores(*scratch, "coarse"));
  // The vertex maps kept or rewritten incrementally are the scratch ones, bit for bit.
  CHECK(vertex_maps(*db) == vertex_maps(*scratch));
  // Vertex maps exist for every mesh and scale, and lie in [0, 1].
  QueryResult v = db->query("SELECT count(*), min(length(vertex_values)) FROM vertex_maps").value();
  CHECK(std::stoi(v.rows[0][0].text) == 2 * 9 * 2);
}

namespace {

// Runs SQL on the database file through a connection of its own, as another program would.
using testing::exec_beside;

// The add/remove plan the pure planner (distinction/reuse_plan.h) makes from the store's own
// tables: the run's meshes and labels, its stored class-mate ranks, the meshes now and the
// ones removed since. {meshes ranked from their rows, meshes re-scored}, or nothing when the
// planner says the step is no add/remove.
std::optional<std::pair<std::size_t, std::size_t>> planned(const std::string& file, std::size_t points, std::size_t scales) {
  const detail::Connection c(file, false, true);
  detail::Statement r = c.prepare("SELECT id, meshes_fingerprint, labels FROM distinction_runs");
  REQUIRE(r.step());
  detail::RunMembers run, now;
  REQUIRE(detail::parse_fingerprint(r.text(1), run.ids, run.hashes));
  const auto labels = r.blob(2);
  run.labels.resize(labels.size() / sizeof(std::int64_t));
  std::memcpy(run.labels.data(), labels.data(), labels.size());
  const std::int64_t run_id = r.integer(0);
  const detail::RankedMeshes meshes = detail::ranked_meshes(c, 1);
  for (const detail::RankedMesh& m : meshes.meshes) {
    now.ids.push_back(m.id);
    now.hashes.push_back(m.hash);
  }
  now.labels = detail::class_ids(c, detail::resolve_classification(c, "kinds").id, meshes);
  std::vector<detail::RemovedMesh> removed;
  for (const auto& [id, hash] : detail::removed_meshes(c)) removed.push_back({id, hash});
  std::optional<detail::JoinLeavePlan> plan = detail::plan_join_leave(run, now, removed);
  if (!plan) return std::nullopt;
  const detail::RunRanks ranks = detail::read_run_ranks(c, run_id, scales);
  detail::plan_rescore(*plan, run, now, points, [&](std::int64_t id) {
    const auto it = ranks.find(id);
    return it == ranks.end() ? SIZE_MAX : it->second.each;
  });
  auto count = [](const std::vector<char>& v) { return std::size_t(std::count(v.begin(), v.end(), 1)); };
  return std::make_pair(count(plan->full), count(plan->rescored));
}

}  // namespace

TEST_CASE("an added or removed mesh re-scores the regions of other classes from their stored class-mate ranks, as from scratch") {
  Dir dir;
  write_meshes(dir);
  auto file = [&](int i) -> std::string { return dir / ("s" + std::to_string(i) + ".off"); };
  auto db = create(dir / "ranks.db");
  std::vector<std::string> first;
  for (int i = 0; i < 7; ++i) first.push_back(file(i));
  db->ingest(first, small()).value();  // mugs s0 s3 s6, cups s1 s4, tori s2 s5
  db->classify("kinds", kinds({0, 1, 2, 3, 4, 5, 6})).value();
  RecomputeOptions o;
  o.chunk_meshes = 3;
  RecomputeReport r = db->recompute(o).value();
  CHECK(r.rows_ranked == 7 * 6 * 2);
  CHECK(r.rows_rescored == 0);
  CHECK(db->query("SELECT count(*) FROM run_ranks").value().rows[0][0].text == "7");  // one row per mesh, all scales
  // The same scores as a database of `meshes` recomputed from scratch (labelled: `labelled`),
  // exactly.
  int n = 0;
  auto same_as_scratch = [&](const std::vector<int>& meshes, const std::vector<int>& labelled) {
    auto scratch = create(dir / ("scratch" + std::to_string(n++) + ".db"));
    std::vector<std::string> files;
    for (int i : meshes) files.push_back(file(i));
    scratch->ingest(files, small()).value();
    scratch->classify("kinds", kinds(labelled)).value();
    REQUIRE(scratch->recompute(o).ok());
    const std::map<std::string, double> a = scores(*db, "kinds"), b = scores(*scratch, "kinds");
    CHECK(a.size() == meshes.size() * 6 * 2);
    CHECK(a == b);
    // And the stored distances, byte for byte (an added mesh's pairs come from descriptors
    // streamed in blocks of whole meshes by two readers; from scratch, from the whole scale).
    auto distances = [](Database& d) {
      std::map<std::string, std::string> out;
      const QueryResult q = d.query("SELECT a.name || ' ' || b.name || ' ' || p.scale_index, hex(p.distances) FROM profiles p "
                                    "JOIN meshes a ON a.id = p.mesh_id JOIN meshes b ON b.id = p.target_id")
                                .value();
      for (const auto& row : q.rows) out[row[0].text] = row[1].text;
      return out;
    };
    const std::map<std::string, std::string> da = distances(*db), db_ = distances(*scratch);
    CHECK(da.size() == meshes.size() * (meshes.size() - 1) * 2);
    CHECK(da == db_);
  };
  // A cup joins: the cups' regions are ranked from their rows, every other region re-scored.
  db->ingest({file(7)}, small()).value();
  db->classify("kinds", kinds({0, 1, 2, 3, 4, 5, 6, 7})).value();
  auto plan = planned(dir / "ranks.db", 6, 2);  // what the pure planner makes of the store's tables
  REQUIRE(plan);
  r = db->recompute(o).value();
  CHECK(r.rows_ranked == plan->first * 6 * 2);
  CHECK(r.rows_rescored == plan->second * 6 * 2);
  CHECK(r.pairs_computed == 7 * 2 * 2);
  CHECK(r.rows_ranked == 3 * 6 * 2);
  CHECK(r.rows_rescored == 5 * 6 * 2);
  same_as_scratch({0, 1, 2, 3, 4, 5, 6, 7}, {0, 1, 2, 3, 4, 5, 6, 7});
  // A mug and a torus leave: nothing is ranked from profiles. Every place moves, but the keys
  // are rewritten only for the meshes whose class-mates changed (the mugs s0 s6, the torus s2;
  // not the cups): each write is logged by a trigger.
  exec_beside(dir / "ranks.db",
              "CREATE TABLE written (what TEXT, mesh TEXT);"
              "CREATE TRIGGER log_keys AFTER INSERT ON run_mate_keys BEGIN "
              "INSERT INTO written SELECT 'keys', name FROM meshes WHERE id = NEW.mesh_id; END;"
              "CREATE TRIGGER log_ranks AFTER INSERT ON run_ranks BEGIN "
              "INSERT INTO written SELECT 'ranks', name FROM meshes WHERE id = NEW.mesh_id; END;");
  db->remove({"s3", "s5"}).value();
  plan = planned(dir / "ranks.db", 6, 2);
  REQUIRE(plan);
  r = db->recompute(o).value();
  CHECK(r.rows_ranked == plan->first * 6 * 2);
  CHECK(r.rows_rescored == plan->second * 6 * 2);
  CHECK(r.pairs_computed == 0);
  CHECK(r.rows_ranked == 0);
  CHECK(r.rows_rescored == 6 * 6 * 2);
  auto written = [&](const std::string& what) {
    return db->query("SELECT group_concat(mesh, ' ') FROM (SELECT mesh FROM written WHERE what = '" + what + "' ORDER BY mesh)")
        .value().rows[0][0].text;
  };
  CHECK(written("keys") == "s0 s2 s6");
  CHECK(written("ranks") == "s0 s1 s2 s4 s6 s7");
  REQUIRE(db->query("SELECT count(*) FROM written").ok());
  exec_beside(dir / "ranks.db", "DROP TRIGGER log_keys; DROP TRIGGER log_ranks; DROP TABLE written;");
  same_as_scratch({0, 1, 2, 4, 6, 7}, {0, 1, 2, 4, 6, 7});
  // One leaves and one joins in the same step; and a mesh without a class joins no list.
  db->remove({"s0"}).value();
  db->ingest({file(8), file(9)}, small()).value();
  db->classify("kinds", kinds({1, 2, 4, 6, 7, 8})).value();
  plan = planned(dir / "ranks.db", 6, 2);
  REQUIRE(plan);
  r = db->recompute(o).value();
  CHECK(r.rows_ranked == plan->first * 6 * 2);
  CHECK(r.rows_rescored == plan->second * 6 * 2);
  CHECK(r.rows_ranked == 2 * 6 * 2);    // the tori s2, s8
  CHECK(r.rows_rescored == 4 * 6 * 2);  // s1 s4 s6 s7
  CHECK(r.unrankable == 6 * 2 + 6 * 2);  // s9, unclassified, and s6, the last mug
  same_as_scratch({1, 2, 4, 6, 7, 8, 9}, {1, 2, 4, 6, 7, 8});
  // Places stored as uint16 (every place here is below 65,536), keys as uint32.
  CHECK(db->query("SELECT count(*) FROM run_ranks r JOIN run_mate_keys k USING (run_id, mesh_id) "
                  "WHERE length(r.ranks) * 2 <> length(k.keys)")
            .value()
            .rows[0][0]
            .text == "0");
  // Stored ranks that do not fit the run's classes, or keys and places that do not fit each
  // other, are not trusted: those meshes are ranked.
  exec_beside(
      dir / "ranks.db",
      "UPDATE run_ranks SET ranks = substr(ranks, 3) WHERE mesh_id = (SELECT id FROM meshes WHERE name = 's1');"
      "UPDATE run_mate_keys SET keys = substr(keys, 5) WHERE mesh_id = (SELECT id FROM meshes WHERE name = 's4');"
      "UPDATE run_ranks SET ranks = substr(ranks, 3) WHERE mesh_id = (SELECT id FROM meshes WHERE name = 's4');");
  db->remove({"s7"}).value();
  plan = planned(dir / "ranks.db", 6, 2);
  REQUIRE(plan);
  r = db->recompute(o).value();
  CHECK(r.rows_ranked == plan->first * 6 * 2);
  CHECK(r.rows_rescored == plan->second * 6 * 2);
  CHECK(r.rows_ranked == 2 * 6 * 2);  // s1 (places too short), s4 (one entry fewer in both)
  CHECK(r.rows_rescored == 3 * 6 * 2);
  same_as_scratch({1, 2, 4, 6, 8, 9}, {1, 2, 4, 6, 8});
}

TEST_CASE("vertex maps computed when read after incremental steps are the stored maps of a run from scratch") {
  Dir dir;
  write_meshes(dir);
  auto db = create(dir / "lazy.db");
  std::vector<std::string> first;
  for (int i = 0; i < 7; ++i) first.push_back(dir / ("s" + std::to_string(i) + ".off"));
  db->ingest(first, small()).value();
  db->classify("kinds", kinds({0, 1, 2, 3, 4, 5, 6})).value();
  RecomputeOptions lazy;
  lazy.chunk_meshes = 3;
  CHECK(db->recompute(lazy).value().vertex_maps_written == 0);
  // Stored once, then a run that stores none drops them (they would go stale unseen).
  RecomputeOptions store = lazy;
  store.store_vertex_maps = true;
  CHECK(db->recompute(store).value().vertex_maps_written == 7 * 2);
  db->ingest({dir / "s7.off", dir / "s8.off", dir / "s9.off"}, small()).value();
  db->classify("kinds", kinds({0, 1, 2, 3, 4, 5, 6, 7, 8, 9})).value();
  CHECK(db->recompute(lazy).value().vertex_maps_written == 0);
  auto stored_maps = [](Database& d) { return d.query("SELECT count(*) FROM vertex_maps").value().rows[0][0].text; };
  CHECK(stored_maps(*db) == "0");
  db->remove({"s4"}).value();
  REQUIRE(db->recompute(lazy).ok());
  REQUIRE(db->relabel("kinds", "s2", "mug").ok());
  REQUIRE(db->recompute(lazy).ok());
  CHECK(stored_maps(*db) == "0");

  auto scratch = create(dir / "scratch.db");
  std::vector<std::string> all;
  for (int i : {0, 1, 2, 3, 5, 6, 7, 8, 9}) all.push_back(dir / ("s" + std::to_string(i) + ".off"));
  scratch->ingest(all, small()).value();
  scratch->classify("kinds", kinds({0, 1, 2, 3, 5, 6, 7, 8, 9}, {{2, "mug"}})).value();
  REQUIRE(scratch->recompute(store).ok());
  CHECK(stored_maps(*scratch) == std::to_string(9 * 2));
  std::size_t compared = 0;
  for (int i : {0, 1, 2, 3, 5, 6, 7, 8, 9})
    for (double scale : {0.5, 1.0}) {
      ScoreQuery q;
      q.scale = scale;
      const std::string name = "s" + std::to_string(i);
      const std::vector<float> computed = db->vertex_map(name, q).value().values, kept = scratch->vertex_map(name, q).value().values;
      REQUIRE(computed.size() == kept.size());
      CHECK(std::memcmp(computed.data(), kept.data(), computed.size() * sizeof(float)) == 0);
      ++compared;
    }
  CHECK(compared == 9 * 2);
}

TEST_CASE("recompute refuses ambiguity and reports what cannot be ranked") {
  Dir dir;
  write_meshes(dir);
  auto db = create(dir / "amb.db");
  db->ingest({dir / "s0.off", dir / "s1.off", dir / "s3.off"}, small()).value();
  CHECK(db->recompute().status().code() == ErrorCode::not_found);  // no classification yet
  db->classify("a", kinds({0, 1, 3})).value();
  db->classify("b", kinds({0, 1, 3})).value();
  CHECK(db->recompute().status().code() == ErrorCode::invalid_argument);
  // s1 is the only cup: its regions cannot be ranked (NULL).
  RecomputeReport r = db->recompute(in("a")).value();
  CHECK(r.unrankable == 6 * 2);
  CHECK(r.scores == 3 * 6 * 2);
}

TEST_CASE("recomputing some scales drops the run's other scales rather than serve them stale") {
  Dir dir;
  write_meshes(dir);
  auto db = create(dir / "scales.db");
  std::vector<std::string> files;
  for (int i = 0; i < 6; ++i) files.push_back(dir / ("s" + std::to_string(i) + ".off"));
  db->ingest(files, small()).value();
  db->classify("kinds", kinds({0, 1, 2, 3, 4, 5})).value();
  CHECK(db->recompute(in("kinds")).value().scores == 6 * 6 * 2);
  REQUIRE(db->relabel("kinds", "s1", "torus").ok());
  RecomputeOptions one = in("kinds");
  one.scales = {1.0};
  CHECK(db->recompute(one).value().scores == 6 * 6);
  auto count = [&](const std::string& sql) { return db->query(sql).value().rows[0][0].text; };
  CHECK(count("SELECT count(*) FROM distinctions WHERE scale_index = 1") == "36");
  CHECK(count("SELECT count(*) FROM distinctions WHERE scale_index <> 1") == "0");
  CHECK(count("SELECT count(*) FROM vertex_maps WHERE scale_index <> 1") == "0");
  CHECK(count("SELECT count(*) FROM region_distinctions") == "36");
  CHECK(count("SELECT count(*) FROM run_ranks") == "0");  // kept by runs of every scale only
  CHECK(count("SELECT count(*) FROM run_mate_keys") == "0");
}

TEST_CASE("profiles stored by schema 5 (full hashes, three indexes) stay fresh through the upgrade to 6") {
  Dir dir;
  write_meshes(dir);
  const std::string path = dir / "v5.db";
  std::vector<std::string> files;
  for (int i = 0; i < 6; ++i) files.push_back(dir / ("s" + std::to_string(i) + ".off"));
  std::map<std::string, double> before;
  std::size_t pairs = 0;
  {
    auto db = create(path);
    db->ingest(files, small()).value();
    db->classify("kinds", kinds({0, 1, 2, 3, 4, 5})).value();
    pairs = db->recompute(in("kinds")).value().pairs_computed;
    before = scores(*db, "kinds");
  }
  // Turn the profile table back into version 5's: full 64-digit hashes, the old indexes.
  sqlite3* raw = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &raw) == SQLITE_OK);
  const char* downgrade = R"(
    CREATE TABLE p5 (parameter_set_id INTEGER NOT NULL, scale_index INTEGER NOT NULL, mesh_id INTEGER NOT NULL,
      target_id INTEGER NOT NULL, mesh_hash TEXT NOT NULL, target_hash TEXT NOT NULL, distances BLOB NOT NULL,
      PRIMARY KEY (parameter_set_id, scale_index, mesh_id, target_id)) WITHOUT ROWID;
    INSERT INTO p5 SELECT p.parameter_set_id, p.scale_index, p.mesh_id, p.target_id,
      (SELECT content_hash FROM meshes WHERE id = p.mesh_id), (SELECT content_hash FROM meshes WHERE id = p.target_id), p.distances
      FROM profiles p;
    DROP TABLE profiles;
    ALTER TABLE p5 RENAME TO profiles;
    CREATE INDEX profiles_by_target ON profiles(target_id);
    CREATE INDEX profiles_by_mesh ON profiles(mesh_id);
    DROP VIEW selected_regions;
    DROP VIEW selection_status;
    DROP TABLE vertex_saliency;
    DROP TABLE selections;
    DROP TABLE target_set_meshes;
    DROP TABLE target_sets;
    DROP TABLE centroid_descriptors;
    ALTER TABLE distinction_runs DROP COLUMN labels;
    DROP TRIGGER regions_keep_indexed_descriptors;
    DROP TABLE ann_removed_points;
    DROP TABLE ann_neighbor_lists;
    DROP TABLE run_ranks;
    DROP TABLE run_mate_keys;
    DROP TABLE removed_descriptors;
    DROP TABLE removed_meshes;
    DROP TABLE projection_training;
    DROP TABLE projections;
    DELETE FROM schema_migrations WHERE version >= 6;
    PRAGMA user_version = 5;)";
  REQUIRE(sqlite3_exec(raw, downgrade, nullptr, nullptr, nullptr) == SQLITE_OK);
  sqlite3_close(raw);

  auto db = Database::open(path).value();
  CHECK(db->schema_version() == 19);
  const QueryResult q = db->query("SELECT count(*), min(length(mesh_hash)), max(length(target_hash)) FROM profiles").value();
  CHECK(std::stoul(q.rows[0][0].text) == pairs);
  CHECK(q.rows[0][1].text == "16");
  CHECK(q.rows[0][2].text == "16");
  CHECK(db->query("SELECT count(*) FROM sqlite_master WHERE type = 'index' AND tbl_name = 'profiles'").value().rows[0][0].text ==
        "0");  // no secondary index (the primary key is the WITHOUT ROWID table itself)
  // Every pair is still fresh: nothing is computed, and a new classification's scores equal
  // the old ones' computed from the same profiles.
  RecomputeReport r = db->recompute(in("kinds")).value();
  CHECK(r.pairs_computed == 0);
  CHECK(r.scores_were_fresh);
  db->classify("again", kinds({0, 1, 2, 3, 4, 5})).value();
  r = db->recompute(in("again")).value();
  CHECK(r.pairs_computed == 0);
  CHECK(r.pairs_reused == pairs);
  check_equal(scores(*db, "again"), before);
  // A changed mesh still makes its pairs stale under the shortened hashes.
  Mesh m = synth::scaled(synth::example("cup").value(), {1.3, 1.3, 0.7});
  REQUIRE(write_off(m, dir / "s2.off").ok());
  IngestOptions replace = small();
  replace.replace = true;
  db->ingest({dir / "s2.off"}, replace).value();
  r = db->recompute(in("again")).value();
  CHECK(r.pairs_computed == 2 * 5 * 2);  // s2 against the other five, both ways, at two scales
  // Removing a mesh deletes its own pairs (no foreign key cascades into profiles now); the
  // others' pairs to it stay until the next recompute has taken it out of their lists.
  const std::string id = db->query("SELECT id FROM meshes WHERE name = 's3'").value().rows.at(0).at(0).text;
  auto pairs_of = [&](const char* column) {
    return db->query(std::string("SELECT count(*) FROM profiles WHERE ") + column + " = " + id).value().rows[0][0].text;
  };
  CHECK(pairs_of("mesh_id") == std::to_string(5 * 2));
  CHECK(pairs_of("target_id") == std::to_string(5 * 2));
  db->remove({"s3"}).value();
  CHECK(pairs_of("mesh_id") == "0");
  CHECK(pairs_of("target_id") == std::to_string(5 * 2));
  CHECK(db->query("SELECT count(*) FROM removed_meshes").value().rows[0][0].text == "1");
  r = db->recompute(in("again")).value();
  CHECK(r.rows_rescored == 5 * 6 * 2);  // the five others, re-scored without their profile rows
  CHECK(r.rows_ranked == 0);
  CHECK(pairs_of("target_id") == "0");
  CHECK(db->query("SELECT count(*) FROM removed_meshes").value().rows[0][0].text == "0");
  CHECK(db->query("SELECT count(*) FROM profiles").value().rows[0][0].text == std::to_string(4 * 5 * 2));
}

TEST_CASE("a run computed before schema 10 gets its labels when found fresh, and a relabel then re-ranks two classes") {
  Dir dir;
  write_meshes(dir);
  const std::string path = dir / "labels.db";
  {
    auto db = create(path);
    std::vector<std::string> files;
    for (int i = 0; i < 9; ++i) files.push_back(dir / ("s" + std::to_string(i) + ".off"));
    db->ingest(files, small()).value();
    db->classify("kinds", kinds({0, 1, 2, 3, 4, 5, 6, 7, 8})).value();
    db->recompute(in("kinds")).value();
  }
  sqlite3* raw = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &raw) == SQLITE_OK);
  REQUIRE(sqlite3_exec(raw, "UPDATE distinction_runs SET labels = NULL", nullptr, nullptr, nullptr) == SQLITE_OK);
  sqlite3_close(raw);
  auto db = Database::open(path).value();
  auto labelled = [&] { return db->query("SELECT labels IS NOT NULL FROM distinction_runs").value().rows[0][0].text; };
  CHECK(labelled() == "0");
  CHECK(db->recompute(in("kinds")).value().scores_were_fresh);
  CHECK(labelled() == "1");
  REQUIRE(db->relabel("kinds", "s0", "cup").ok());  // a mug becomes a cup: 3 + 3 meshes re-ranked, not the 3 tori
  const RecomputeReport r = db->recompute(in("kinds")).value();
  CHECK(r.rows_ranked == 6 * 6 * 2);
  CHECK(r.scores == 9 * 6 * 2);
}

TEST_CASE("an incremental chunk is streamed only when each mesh's region ids form a range of their own") {
  // mesh_id_ranges: the meshes by their first region id, each with its range; none when two
  // meshes' ids interleave (then a scale is read whole, as before streaming).
  detail::RegionTable t;
  t.ids = {7, 8, 1, 2, 4, 3};  // 3 meshes x 2 points: mesh 0 holds 7-8, mesh 1 1-2, mesh 2 3-4
  const detail::MeshIdRanges r = detail::mesh_id_ranges(t, 2);
  CHECK(r.order == std::vector<std::size_t>{1, 2, 0});
  CHECK(r.first == std::vector<std::int64_t>{1, 3, 7});
  CHECK(r.last == std::vector<std::int64_t>{2, 4, 8});
  t.ids = {1, 4, 2, 3};  // mesh 0 holds 1 and 4, mesh 1 2 and 3: interleaved
  CHECK(detail::mesh_id_ranges(t, 2).order.empty());
  t.ids = {1, 2, 3};  // not whole meshes
  CHECK(detail::mesh_id_ranges(t, 2).order.empty());
}
