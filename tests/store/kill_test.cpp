// Crash safety of ingest and recompute (SIGKILL at random moments, many times).
// Ingest: after every kill the database opens, passes PRAGMA integrity_check, and holds every
// mesh whose ingest committed, complete with all its regions and descriptors; the count of
// committed meshes never goes down; readers work while the writer runs (WAL); a final run
// completes the set. Recompute: committed profile chunks survive whole, and the runs that
// follow resume and end with exactly the scores of an uninterrupted recompute.
#include <doctest/doctest.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <thread>

#include "distinct/store.h"
#include "distinct/synth.h"
#include "distinct/store.h"
#include "util/random.h"

extern char** environ;

using namespace distinct;
namespace fs = std::filesystem;

namespace {

constexpr int kMeshes = 48, kPoints = 16, kScales = 4;

pid_t spawn(std::vector<std::string> args) {
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, DISTINCT_CLI, &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  REQUIRE(rc == 0);
  return pid;
}

pid_t spawn_ingest(const std::string& db, const std::string& dir) {
  return spawn({DISTINCT_CLI, "ingest", db, dir, "-n", std::to_string(kPoints), "-j", "2"});
}

// Checks the database after a kill; returns the number of committed meshes.
std::size_t check_database(const std::string& path) {
  Result<std::unique_ptr<Database>> opened = Database::open(path);
  REQUIRE_MESSAGE(opened.ok(), opened.status().to_string());
  Database& db = **opened;
  CHECK(db.query("PRAGMA integrity_check").value().rows.at(0).at(0).text == "ok");
  const std::vector<MeshRow> meshes = db.meshes().value();
  for (const MeshRow& m : meshes) {
    INFO("mesh " << m.name);
    CHECK(m.regions == std::size_t(kPoints));
  }
  const QueryResult d = db.query("SELECT count(*) FROM descriptors").value();
  CHECK(std::stoul(d.rows[0][0].text) == meshes.size() * kPoints * kScales);
  const QueryResult runs = db.query("SELECT count(*) FROM descriptor_runs").value();
  CHECK(std::stoul(runs.rows[0][0].text) == meshes.size());
  return meshes.size();
}

}  // namespace

TEST_CASE("SIGKILL at random moments never loses or half-writes a committed mesh") {
  const fs::path dir = fs::temp_directory_path() / ("distinct_kill_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "meshes");
  detail::SplitMix64 rng(99);
  const std::vector<std::string> shapes = synth::example_names();
  for (int i = 0; i < kMeshes; ++i) {
    const double s = 0.5 + rng.uniform();
    Mesh m = synth::scaled(synth::example(shapes[i % shapes.size()]).value(), {s, s * (0.8 + 0.4 * rng.uniform()), s});
    REQUIRE(write_off(m, (dir / "meshes" / ("shape" + std::to_string(i) + ".off")).string()).ok());
  }
  const std::string db = (dir / "kill.db").string();
  {
    OpenOptions o;
    o.create = true;
    REQUIRE(Database::open(db, o).ok());
  }
  std::size_t committed = 0, kills = 0, reads_during_ingest = 0;
  for (int round = 0; round < 30 && committed < std::size_t(kMeshes); ++round) {
    const pid_t pid = spawn_ingest(db, (dir / "meshes").string());
    const auto delay = std::chrono::milliseconds(10 + int(rng.uniform() * 400));
    const auto until = std::chrono::steady_clock::now() + delay;
    // Readers during the write (WAL): a read-only open and a query must work.
    while (std::chrono::steady_clock::now() < until) {
      OpenOptions ro;
      ro.read_only = true;
      Result<std::unique_ptr<Database>> reader = Database::open(db, ro);
      if (reader.ok() && (*reader)->query("SELECT count(*) FROM meshes").ok()) ++reads_during_ingest;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    kill(pid, SIGKILL);
    int status = 0;
    waitpid(pid, &status, 0);
    if (WIFSIGNALED(status)) ++kills;
    const std::size_t now = check_database(db);
    CHECK(now >= committed);
    committed = now;
    MESSAGE("round " << round << ": killed after " << delay.count() << " ms, " << committed << " meshes committed");
  }
  CHECK(kills >= 8);
  CHECK(reads_during_ingest > 0);
  // A last, uninterrupted run completes the set.
  const pid_t pid = spawn_ingest(db, (dir / "meshes").string());
  int status = 0;
  waitpid(pid, &status, 0);
  CHECK(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  CHECK(check_database(db) == std::size_t(kMeshes));
  fs::remove_all(dir);
}

TEST_CASE("SIGKILL during recompute: the database stays whole and the next run resumes to the same scores") {
  const fs::path dir = fs::temp_directory_path() / ("distinct_kill_recompute_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "meshes");
  const std::string db = (dir / "r.db").string(), ref = (dir / "ref.db").string();
  const std::vector<synth::DemoMesh> demo = synth::demo_database(3, 8);
  std::string classes;
  for (const synth::DemoMesh& m : demo) {
    REQUIRE(write_off(m.mesh, (dir / "meshes" / (m.name + ".off")).string()).ok());
    classes += m.name + " " + m.cls + "\n";
  }
  {
    OpenOptions o;
    o.create = true;
    auto d = Database::open(db, o).value();
    IngestOptions io;
    io.points = 32;
    REQUIRE(d->ingest({(dir / "meshes").string()}, io).value().added == demo.size());
    REQUIRE(d->classify("demo", parse_class_list(classes, "classes").value()).ok());
  }
  fs::copy_file(db, ref);
  {
    auto r = Database::open(ref).value();
    REQUIRE(r->recompute().ok());
  }
  detail::SplitMix64 rng(5);
  std::size_t pairs = 0, kills = 0;
  bool finished = false;
  // Kill times are drawn from [5, 5 + window) ms. A slow build (sanitizers) or a loaded machine
  // may not commit its first chunk within 155 ms: the window then widens by half after each
  // round that committed nothing, so that every round can still land mid-run.
  double window = 150;
  for (int round = 0; round < 25 && !finished; ++round) {
    const pid_t pid = spawn({DISTINCT_CLI, "recompute", db, "--chunk-meshes", "1"});
    std::this_thread::sleep_for(std::chrono::milliseconds(5 + int(rng.uniform() * window)));
    kill(pid, SIGKILL);
    int status = 0;
    waitpid(pid, &status, 0);
    finished = WIFEXITED(status) && WEXITSTATUS(status) == 0;
    kills += WIFSIGNALED(status);
    auto d = Database::open(db).value();
    CHECK(d->query("PRAGMA integrity_check").value().rows.at(0).at(0).text == "ok");
    const QueryResult q = d->query("SELECT count(*), coalesce(min(length(distances)), 128), coalesce(max(length(distances)), 128) FROM profiles").value();
    const std::size_t now = std::stoul(q.rows[0][0].text);
    CHECK(q.rows[0][1].text == "128");  // 32 float32 per stored pair: never half-written
    CHECK(q.rows[0][2].text == "128");
    CHECK(now >= pairs);  // committed chunks are never lost
    if (now == pairs && !finished) window = std::min(window * 1.5, 10000.0);
    pairs = now;
  }
  MESSAGE(kills << " kills during recompute, " << pairs << " profile pairs committed before the last run");
  CHECK(kills >= 3);
  auto d = Database::open(db).value();
  const RecomputeReport last = d->recompute().value();
  if (kills > 0 && !finished) CHECK(last.pairs_reused > 0);  // resumed, not restarted
  const char* q =
      "SELECT m.name || '/' || r.point_index || '/' || ds.scale_index, coalesce(ds.value, -1) FROM distinctions ds "
      "JOIN regions r ON r.id = ds.region_id JOIN meshes m ON m.id = r.mesh_id ORDER BY 1";
  const QueryResult a = d->query(q).value(), b = Database::open(ref).value()->query(q).value();
  REQUIRE(a.rows.size() == demo.size() * 32 * 4);
  REQUIRE(a.rows.size() == b.rows.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.rows.size(); ++i) differ += a.rows[i][0].text != b.rows[i][0].text || a.rows[i][1].text != b.rows[i][1].text;
  CHECK(differ == 0);
  d.reset();
  fs::remove_all(dir);
}
