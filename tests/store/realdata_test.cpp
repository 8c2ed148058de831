// Tests on the real classified databases in ../shared/data (SHREC 2007 watertight, Princeton
// Shape Benchmark training split). Outside CI they are skipped (exit 77, reported by ctest as
// skipped) when the data is absent; under CI=true a missing ../shared/data is a failure.
#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <numbers>
#include <string>

#include "bench/bench_util.h"
#include "distinct/descriptor.h"
#include "distinct/retrieval.h"
#include "distinct/store.h"
#include "retrieval_identity.h"
#include "rotation_util.h"
#include "util/random.h"

using namespace distinct;
using distinct::test::random_rotation;
using distinct::test::rotate_point;
namespace fs = std::filesystem;

namespace {

std::string g_data;  // unpacked data root (has shrec07/ and psb-train/)

std::string shared_dir() {
  if (const char* env = std::getenv("DISTINCT_SHARED")) return env;
  return DISTINCT_SHARED_DIR;
}

// Runs ../shared/data/unpack.sh and returns the directory it prints, or "" on failure.
std::string unpack(const std::string& script) {
  std::string out;
  if (FILE* p = popen(("bash '" + script + "'").c_str(), "r")) {
    char buf[4096];
    while (std::fgets(buf, sizeof buf, p)) out += buf;
    if (pclose(p) != 0) return "";
  }
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  const std::size_t nl = out.rfind('\n');  // the script prints DEST last
  return nl == std::string::npos ? out : out.substr(nl + 1);
}

double rel(const float* a, const float* b, std::size_t n) {
  double d = 0, s = 0;
  for (std::size_t i = 0; i < n; ++i) {
    d += (double(a[i]) - b[i]) * (double(a[i]) - b[i]);
    s += double(a[i]) * a[i];
  }
  return std::sqrt(d / s);
}


// Leave-one-out centroid-descriptor retrieval over a directory and its .cla.
Evaluation centroid_retrieval(const std::string& dir, const std::string& cla_path) {
  const HarmonicShapeDescriptor hsd;
  const bench::CentroidRun run = bench::centroid_retrieval(dir, read_cla(cla_path).value(), hsd, 2);
  return run.evaluation.value();
}

void check_within(const Evaluation& ev, const double ref[5], double tolerance) {
  const double got[5] = {100 * ev.mean.nearest_neighbor, 100 * ev.mean.first_tier, 100 * ev.mean.second_tier,
                         100 * ev.mean.e_measure, 100 * ev.mean.dcg};
  const char* names[5] = {"NN", "FT", "ST", "E", "DCG"};
  for (int k = 0; k < 5; ++k) {
    MESSAGE(std::string(names[k]) << " " << got[k] << " (reference " << ref[k] << ")");
    CHECK(got[k] >= ref[k] - tolerance);
  }
}

}  // namespace

TEST_CASE("every real mesh loads, dropped triangles are counted") {
  for (const char* set : {"shrec07/off", "psb-train/obj"}) {
    const std::vector<std::string> files = bench::mesh_files(g_data + "/" + set);
    std::size_t dropped = 0, meshes_with_drops = 0, failed = 0;
    for (const std::string& f : files) {
      LoadReport r;
      Result<Mesh> m = read_mesh(f, &r);
      if (!m.ok()) {
        ++failed;
        FAIL_CHECK(m.status().to_string());
        continue;
      }
      dropped += r.degenerate_dropped;
      meshes_with_drops += r.degenerate_dropped > 0;
    }
    MESSAGE(std::string(set) << ": " << files.size() << " meshes, " << failed << " failed, " << dropped
                << " zero-area triangles dropped in " << meshes_with_drops << " meshes");
    CHECK(files.size() == (std::string(set) == "shrec07/off" ? 400u : 644u));
    CHECK(failed == 0);
  }
}

TEST_CASE("rotation invariance on real meshes") {
  // Bound chosen from measurement (3 meshes x 3 rotations x 4 scales): the mean relative L2
  // difference is 0.009-0.03 on the SHREC meshes and up to 0.051 on the thin-winged PSB F117
  // (voxelization of thin parts), while descriptors of neighbouring regions differ by
  // 0.27-0.34. 0.08 leaves headroom over the worst measured case and is still under a third of
  // the difference between regions, so a descriptor that is not rotation invariant fails.
  const HarmonicShapeDescriptor hsd;
  detail::SplitMix64 rng(2024);
  for (const char* file : {"shrec07/off/1.off", "shrec07/off/281.off", "psb-train/obj/m1298.obj"}) {
    const Mesh mesh = read_mesh(g_data + "/" + file).value();
    DescribeOptions opt;
    opt.sampling.count = 24;
    const MeshDescriptors a = describe_mesh(mesh, hsd, opt).value();
    const std::size_t n = a.points.size(), dim = a.info.dimension;
    double spread = 0;
    for (std::size_t i = 0; i + 1 < n; ++i) spread += rel(a.at(2, i), a.at(2, i + 1), dim) / double(n - 1);
    for (int trial = 0; trial < 3; ++trial) {
      const auto r = random_rotation(rng);
      Mesh rotated = mesh;
      for (Vec3& v : rotated.vertices) v = rotate_point(r, v);
      std::vector<Vec3> centres;
      for (const SurfacePoint& p : a.points) centres.push_back(rotate_point(r, p.position));
      for (std::size_t s = 0; s < a.scales.size(); ++s) {
        std::vector<float> b(n * dim);
        REQUIRE(hsd.describe(rotated, centres, a.scales[s] * a.frame.radius_max, b.data()).ok());
        double mean = 0;
        for (std::size_t i = 0; i < n; ++i) mean += rel(a.at(s, i), &b[i * dim], dim) / double(n);
        MESSAGE(std::string(file) << " rotation " << trial << " scale " << a.scales[s] << ": mean relative difference " << mean
                     << " (neighbouring regions differ by " << spread << ")");
        CHECK(mean < 0.08);
      }
    }
  }
}

TEST_CASE("centroid descriptor retrieval matches the reference implementation within 2 points") {
  // Kazhdan's reference global descriptor (64^3, 32 x 16) on exactly these files (issue 2).
  SUBCASE("SHREC 2007") {
    const double ref[5] = {86.8, 43.2, 56.7, 39.7, 76.7};
    check_within(centroid_retrieval(g_data + "/shrec07/off", g_data + "/shrec07/shrec07.cla"), ref, 2.0);
  }
  SUBCASE("PSB training subset") {
    const double ref[5] = {63.9, 36.9, 48.0, 26.7, 63.9};
    check_within(centroid_retrieval(g_data + "/psb-train/obj", g_data + "/psb-train/train-present.cla"), ref, 2.0);
  }
}

TEST_CASE("the default query ranks a real store as the default evaluation's row (paper protocol)") {
  // SHREC07's first five classes (100 meshes), the default sampling and scales.
  const fs::path dir = fs::temp_directory_path() / ("distinct_real_identity_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  OpenOptions create;
  create.create = true;
  auto db = Database::open((dir / "s.db").string(), create).value();
  std::vector<std::string> paths;
  std::string list;
  static const char* names[] = {"Human", "Cup", "Glasses", "Airplane", "Ant"};
  for (int id = 1; id <= 100; ++id) {
    paths.push_back(g_data + "/shrec07/off/" + std::to_string(id) + ".off");
    list += std::to_string(id) + " " + names[(id - 1) / 20] + "\n";
  }
  REQUIRE(db->ingest(paths, IngestOptions{}).value().added >= 98);
  db->classify("shrec", parse_class_list(list, "shrec").value()).value();
  db->recompute().value();
  distinct::test::check_default_query_is_eval_row(*db, 8);
  db.reset();
  fs::remove_all(dir);
}

TEST_CASE("exact distinction without profiles equals the profile path on SHREC07, bit for bit") {
  // The whole of SHREC07 at the default sampling, at the smallest and the largest default
  // scale (docs/scale.md "Exact without profiles"; the four scales are independent runs of the
  // same code, and all four cost the suite ~3 minutes more): one ingest, two copies, one
  // recompute storing its profiles and one keeping none; every score's bits and every
  // region's kept class-mate ranks compared.
  const fs::path dir = fs::temp_directory_path() / ("distinct_real_free_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  OpenOptions create;
  create.create = true;
  {
    auto db = Database::open((dir / "with.db").string(), create).value();
    std::vector<std::string> paths;
    for (int id = 1; id <= 400; ++id) paths.push_back(g_data + "/shrec07/off/" + std::to_string(id) + ".off");
    IngestOptions io;
    io.scales = std::vector<double>{0.25, 2.0};
    REQUIRE(db->ingest(paths, io).value().added >= 390);
    db->classify("shrec07", read_cla(g_data + "/shrec07/shrec07.cla").value()).value();
  }
  fs::copy_file(dir / "with.db", dir / "without.db");
  auto with = Database::open((dir / "with.db").string()).value();
  auto without = Database::open((dir / "without.db").string()).value();
  RecomputeOptions drop;
  drop.profile_budget = 0;
  const RecomputeReport rw = with->recompute(RecomputeOptions{}).value();
  const RecomputeReport rf = without->recompute(drop).value();
  CHECK(rw.profiles_stored);
  CHECK_FALSE(rf.profiles_stored);
  MESSAGE("with profiles " << rw.profile_seconds + rw.score_seconds << " s, without " << rf.profile_seconds + rf.score_seconds << " s");
  auto state = [](Database& db, const std::string& sql) {
    std::map<std::string, std::string> out;
    const QueryResult r = db.query(sql).value();
    for (const auto& row : r.rows) out[row[0].text] = row[1].text;
    return out;
  };
  const std::string scores = "SELECT region_id || '/' || scale_index, coalesce(hex(CAST(value AS BLOB)) || printf(':%!.17g', value), 'null') FROM distinctions";
  const std::string ranks = "SELECT mesh_id, hex(ranks) FROM run_ranks";
  for (const std::string& sql : {scores, ranks}) {
    const auto a = state(*with, sql), b = state(*without, sql);
    CHECK(a.size() > 300);
    CHECK(a == b);
    MESSAGE(a.size() << " rows compared");
  }
  CHECK(without->query("SELECT count(*) FROM profiles").value().rows[0][0].text == "0");
  with.reset();
  without.reset();
  fs::remove_all(dir);
}

TEST_CASE("incremental recompute equals from-scratch on a real SHREC subset") {
  const fs::path dir = fs::temp_directory_path() / ("distinct_real_recompute_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  auto off = [&](int id) { return g_data + "/shrec07/off/" + std::to_string(id) + ".off"; };
  auto classes = [&](const std::vector<int>& ids, int relabeled) {
    static const char* names[] = {"Human", "Cup", "Glasses", "Airplane"};
    std::string text;
    for (int id : ids) text += std::to_string(id) + " " + (id == relabeled ? "Cup" : names[(id - 1) / 20]) + "\n";
    return parse_class_list(text, "subset").value();
  };
  IngestOptions io;
  io.points = 16;
  io.scales = std::vector<double>{0.5, 1.0};
  RecomputeOptions ro;
  ro.classification = "shrec";
  ro.chunk_meshes = 4;
  OpenOptions create;
  create.create = true;
  std::vector<int> first, final_ids;
  for (int base : {1, 21, 41})
    for (int k = 0; k < 6; ++k) first.push_back(base + k);
  auto inc = Database::open((dir / "inc.db").string(), create).value();
  std::vector<std::string> paths;
  for (int id : first) paths.push_back(off(id));
  REQUIRE(inc->ingest(paths, io).value().added == first.size());
  inc->classify("shrec", classes(first, 0)).value();
  inc->recompute(ro).value();
  // Add four airplanes, remove a human, relabel a glasses model as a cup.
  REQUIRE(inc->ingest({off(61), off(62), off(63), off(64)}, io).value().added == 4);
  std::vector<int> all = first;
  for (int id : {61, 62, 63, 64}) all.push_back(id);
  inc->classify("shrec", classes(all, 0)).value();
  const RecomputeReport add = inc->recompute(ro).value();
  CHECK(add.pairs_computed == (4 * 21 + 18 * 4) * 2);
  inc->remove({"2"}).value();
  CHECK(inc->recompute(ro).value().pairs_computed == 0);
  REQUIRE(inc->relabel("shrec", "43", "Cup").ok());
  CHECK(inc->recompute(ro).value().pairs_computed == 0);
  for (int id : all)
    if (id != 2) final_ids.push_back(id);
  auto scratch = Database::open((dir / "scratch.db").string(), create).value();
  paths.clear();
  for (int id : final_ids) paths.push_back(off(id));
  scratch->ingest(paths, io).value();
  scratch->classify("shrec", classes(final_ids, 43)).value();
  scratch->recompute(ro).value();
  // The scores of the run(s) matching `run` (runs of other methods stand beside them).
  auto q_of = [](const std::string& run) {
    return "SELECT m.name || '/' || r.point_index || '/' || d.scale_index, coalesce(d.value, -1) FROM distinctions d "
           "JOIN distinction_runs run ON run.id = d.run_id AND " + run +
           " JOIN regions r ON r.id = d.region_id JOIN meshes m ON m.id = r.mesh_id ORDER BY 1";
  };
  const std::string q = q_of("run.method = 'exact'");
  const QueryResult a = inc->query(q).value(), b = scratch->query(q).value();
  REQUIRE(a.rows.size() == final_ids.size() * 16 * 2);
  REQUIRE(a.rows.size() == b.rows.size());
  double worst = 0;
  for (std::size_t i = 0; i < a.rows.size(); ++i) {
    REQUIRE(a.rows[i][0].text == b.rows[i][0].text);
    worst = std::max(worst, std::fabs(std::stod(a.rows[i][1].text) - std::stod(b.rows[i][1].text)));
  }
  MESSAGE("real subset: largest difference incremental vs scratch " << worst << " over " << a.rows.size() << " scores");
  CHECK(worst <= 1e-6);

  // Approximate distinction on the same real descriptors, with neighbour lists short enough
  // to leave most meshes unmet (32 of 336 descriptors per scale): close to exact on average,
  // and exact where the lists are exhaustive (measured: mean difference 0.012, bound 0.04; a
  // wrong mapping from FLANN points to meshes would scramble the rankings).
  RecomputeOptions ao = ro;
  ao.approximate = true;
  ao.neighbors = 32;
  ao.checks = 256;
  const RecomputeReport ar = inc->recompute(ao).value();
  CHECK(ar.ann_built == 2);
  const QueryResult c = inc->query(q_of("run.neighbors = 32")).value();
  REQUIRE(c.rows.size() == a.rows.size());
  double mad = 0;
  for (std::size_t i = 0; i < c.rows.size(); ++i) mad += std::fabs(std::stod(c.rows[i][1].text) - std::stod(a.rows[i][1].text));
  mad /= double(c.rows.size());
  MESSAGE("real subset: approximate (32 neighbours) vs exact, mean absolute difference " << mad);
  CHECK(mad < 0.04);
  ao.neighbors = 21 * 16;
  ao.checks = 100000;
  inc->recompute(ao).value();
  const QueryResult e = inc->query(q_of("run.neighbors = 336")).value();
  REQUIRE(e.rows.size() == a.rows.size());
  double worst_exhaustive = 0;
  for (std::size_t i = 0; i < e.rows.size(); ++i)
    worst_exhaustive = std::max(worst_exhaustive, std::fabs(std::stod(e.rows[i][1].text) - std::stod(a.rows[i][1].text)));
  MESSAGE("real subset: approximate with exhaustive lists vs exact, largest difference " << worst_exhaustive);
  CHECK(worst_exhaustive <= 1e-9);
  inc.reset();
  scratch.reset();
  fs::remove_all(dir);
}

int main(int argc, char** argv) {
  const std::string shared = shared_dir();
  const std::string script = shared + "/data/unpack.sh";
  const bool ci = std::getenv("CI") && std::string(std::getenv("CI")) == "true";
  if (!fs::exists(script)) {
    if (ci) {
      std::fprintf(stderr, "FAIL: real data not found at %s (required when CI=true)\n", script.c_str());
      return 1;
    }
    std::printf("SKIP: real-data tests need ../shared/data (looked for %s; set DISTINCT_SHARED)\n", script.c_str());
    return 77;
  }
  g_data = unpack(script);
  if (g_data.empty() || !fs::exists(g_data + "/shrec07")) {
    std::fprintf(stderr, "FAIL: %s did not unpack the data (got '%s')\n", script.c_str(), g_data.c_str());
    return 1;
  }
  doctest::Context ctx(argc, argv);
  return ctx.run();
}
