// Fault injection (issue 12, "Faults"): an ingest, a classification and a recompute run
// through a VFS that fails the Nth write (I/O error, or a full disk), sync or read and every
// later one, swept over N. Each run must end with a clear error (or succeed when N is past
// its last operation); the database must then open and pass integrity_check, hold each mesh
// complete or not at all, and a run without faults must finish the work with scores equal to
// those of a run never interrupted.
#include <doctest/doctest.h>

#include <algorithm>
#include <fstream>
#include <map>

#include "distinct/store.h"
#include "distinct/synth.h"
#include "fault_vfs.h"
#include "scratch_dir.h"

using namespace distinct;

namespace {

struct Work {
  std::vector<std::string> files;
  Classification kinds;
  // The recomputes of the job: the profile path by default; the issue-41 modes (exact without
  // profiles, then approximate) when set.
  bool scale_modes = false;
};

IngestOptions ingest_options() {
  IngestOptions o;
  o.points = 4;
  o.seed = 3;
  o.scales = std::vector<double>{0.5, 1.0};
  o.threads = 1;
  o.batch = 2;  // several commits per ingest: faults land between and inside them
  return o;
}

RecomputeOptions recompute_options() {
  RecomputeOptions o;
  o.threads = 1;
  o.chunk_meshes = 2;
  o.memory_map = false;
  return o;
}

// Runs the whole job; the first failure's status, or ok.
Status run_job(const std::string& path, const Work& w) {
  OpenOptions o;
  o.create = true;
  o.lock_timeout_seconds = 1;
  Result<std::unique_ptr<Database>> db = Database::open(path, o);
  if (!db.ok()) return db.status();
  Result<IngestReport> in = (*db)->ingest(w.files, ingest_options());
  if (!in.ok()) return in.status();
  if (!in->failures.empty()) return in->failures.front().status;
  Result<ClassifyReport> c = (*db)->classify("kinds", w.kinds);
  if (!c.ok()) return c.status();
  if (!w.scale_modes) {
    Result<RecomputeReport> r = (*db)->recompute(recompute_options());
    if (!r.ok()) return r.status();
  } else {
    RecomputeOptions free = recompute_options();
    free.profile_budget = 0;
    Result<RecomputeReport> r = (*db)->recompute(free);
    if (!r.ok()) return r.status();
    RecomputeOptions approx = recompute_options();
    approx.approximate = true;
    approx.neighbors = 3;
    approx.checks = 16;
    r = (*db)->recompute(approx);
    if (!r.ok()) return r.status();
  }
  return {};
}

// What the job leaves: the scores of every run and region, in order, as text.
std::string scores(Database& db) {
  QueryResult r = db.query(
                        "SELECT r.method || ' ' || m.name, g.point_index, d.scale_index, quote(d.value) "
                        "FROM distinctions d JOIN distinction_runs r ON r.id = d.run_id "
                        "JOIN regions g ON g.id = d.region_id JOIN meshes m ON m.id = g.mesh_id "
                        "ORDER BY r.method, m.name, g.point_index, d.scale_index")
                      .value();
  std::string out;
  for (const auto& row : r.rows) out += row[0].text + " " + row[1].text + " " + row[2].text + " " + row[3].text + "\n";
  return out;
}

std::string check_after_fault(const std::string& path) {
  OpenOptions o;
  Result<std::unique_ptr<Database>> opened = Database::open(path, o);
  if (!opened.ok()) return "does not open: " + opened.status().message();
  Database& db = **opened;
  QueryResult ic = db.query("PRAGMA integrity_check").value();
  if (ic.rows.size() != 1 || ic.rows[0][0].text != "ok") return "integrity_check: " + ic.rows.at(0).at(0).text;
  // Each stored mesh is complete: its descriptor run, all its regions and descriptors.
  QueryResult partial = db.query(
                              "SELECT m.name FROM meshes m WHERE "
                              "(SELECT count(*) FROM descriptor_runs r WHERE r.mesh_id = m.id) != 1 OR "
                              "(SELECT count(*) FROM regions g WHERE g.mesh_id = m.id) != 4 OR "
                              "(SELECT count(*) FROM descriptors d JOIN regions g ON g.id = d.region_id "
                              " WHERE g.mesh_id = m.id) != 8")
                            .value();
  if (!partial.rows.empty()) return "mesh stored in part: " + partial.rows[0][0].text;
  return "";
}

}  // namespace

namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr std::size_t kSweepPoints = 12;
#else
constexpr std::size_t kSweepPoints = 40;
#endif

// Four meshes in `dir` and their two classes.
Work four_meshes(const ScratchDir& dir) {
  Work w;
  for (const char* shape : {"sphere", "torus", "box", "cup"}) {
    w.files.push_back(dir / (std::string(shape) + ".off"));
    REQUIRE(write_off(synth::example(shape).value(), w.files.back()).ok());
  }
  w.kinds = parse_class_list("sphere round\ntorus round\nbox square\ncup square\n", "kinds").value();
  return w;
}

// The sweep: the job once without faults, then with a fault at each of ~40 points of every kind.
void sweep_faults(Work& w, const std::string& dir);

}  // namespace

TEST_CASE("faults injected at every Nth write, sync and read of ingest + recompute lose nothing committed") {
  ScratchDir dir("distinct_fault");
  Work w = four_meshes(dir);
  sweep_faults(w, dir.path.string());
}

// Issue 41's modes write other tables (class-mate ranks instead of profiles; the FLANN index
// and neighbour lists): a fault at any point of those writes, a full disk included, loses
// nothing committed either.
TEST_CASE("faults injected into exact-without-profiles and approximate recomputes lose nothing committed") {
  ScratchDir dir("distinct_fault_modes");
  Work w = four_meshes(dir);
  w.scale_modes = true;
  sweep_faults(w, dir.path.string());
}

namespace {

void sweep_faults(Work& w, const std::string& dir_path) {
  const std::filesystem::path dir(dir_path);
  fault::FaultVfs vfs;
  // The run never interrupted, counting its operations.
  const std::string clean = dir / "clean.db";
  REQUIRE(run_job(clean, w).ok());
  const std::size_t writes = vfs.writes(), syncs = vfs.syncs(), reads = vfs.reads();
  MESSAGE("uninterrupted job: " << writes << " writes, " << syncs << " syncs, " << reads << " reads");
  REQUIRE(writes > 10);
  std::string expected;
  {
    auto db = std::move(Database::open(clean, {}).value());
    expected = scores(*db);
    if (w.scale_modes) {  // both runs are there, and the exact one kept no profile
      REQUIRE(expected.rfind("approx ", 0) == 0);  // in method order
      REQUIRE(expected.find("\nexact ") != std::string::npos);
      REQUIRE(db->query("SELECT count(*) FROM profiles").value().rows.at(0).at(0).text == "0");
    }
  }
  REQUIRE(!expected.empty());

  struct Sweep {
    fault::Kind kind;
    const char* name;
    std::size_t operations;
  };
  const Sweep sweeps[] = {{fault::Kind::write, "write (I/O error)", writes},
                          {fault::Kind::full, "write (disk full)", writes},
                          {fault::Kind::sync, "sync", syncs},
                          {fault::Kind::read, "read", reads}};
  std::size_t runs = 0;
  for (const Sweep& s : sweeps) {
    // Every point when there are few; otherwise ~40 spread evenly (~12 under the sanitizers,
    // where a run is ~10x slower: CI's time), first and last included.
    std::vector<std::size_t> points;
    const std::size_t step = std::max<std::size_t>(1, s.operations / kSweepPoints);
    for (std::size_t n = 1; n <= s.operations; n += step) points.push_back(n);
    if (s.operations > 0 && points.back() != s.operations) points.push_back(s.operations);
    std::size_t failed_runs = 0;
    for (std::size_t n : points) {
      CAPTURE(s.name);
      CAPTURE(n);
      const std::string path = dir / "faulty.db";
      for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(path + suffix);
      vfs.arm(s.kind, n);
      const Status st = run_job(path, w);
      const std::size_t injected = vfs.injected();
      vfs.disarm();
      ++runs;
      if (injected > 0) {
        // A fault was hit: the job ended with a clear error (or absorbed it: SQLite retries
        // some reads, and a failed sync after the last commit can pass unseen).
        if (!st.ok()) {
          ++failed_runs;
          CHECK_MESSAGE((st.code() == ErrorCode::io_error || st.code() == ErrorCode::corruption), st.message());
          CHECK(!st.message().empty());
        }
      } else {
        CHECK_MESSAGE(st.ok(), st.message());
      }
      if (!std::filesystem::exists(path)) continue;  // failed before the file was made
      const std::string problem = check_after_fault(path);
      CHECK_MESSAGE(problem.empty(), problem);
      // The next run, without faults, completes the work: the same scores as never interrupted.
      const Status again = run_job(path, w);
      REQUIRE_MESSAGE(again.ok(), again.message());
      auto db = std::move(Database::open(path, {}).value());
      CHECK(scores(*db) == expected);
    }
    MESSAGE(std::string(s.name) << ": " << points.size() << " injection points of " << s.operations << " operations, "
                   << failed_runs << " runs ended with an error, all resumed to equal scores");
  }
  MESSAGE(runs << " faulty runs in all");
}

}  // namespace
