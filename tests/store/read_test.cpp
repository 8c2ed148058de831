// The library's read side (store.h "Reading back what the store holds"): what an embedding app
// gets back equals what was computed (geometry, regions, descriptors bit for bit, scores and
// vertex maps as stored), stale runs are never served without being asked for, and the
// database remembers the parameters it was made with.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>

#include "distinct/distinction.h"
#include "distinct/store.h"
#include "distinct/synth.h"
#include "scratch_dir.h"
#include "test_support.h"

using namespace distinct;

namespace {

struct Dir : ScratchDir {
  Dir() : ScratchDir("distinct_read_test") {}
};

// Six meshes in three kinds plus one alone in its class; file i is "k<i>.off".
void write_meshes(const Dir& dir) {
  testing::write_kinds(dir.path, "k", 7, [](int i) {
    const double a = 0.8 + 0.05 * i;
    return std::array<double, 3>{a, 1.0, 2.0 - a};
  });
}

IngestOptions small() { return testing::small(6); }

Classification kinds(const std::string& moved_class = "") {
  std::map<int, std::string> moved;
  if (!moved_class.empty()) moved[0] = moved_class;
  return testing::kinds_of("k", {0, 1, 2, 3, 4, 5}, moved, "k6 loner\n");
}

std::unique_ptr<Database> build(const Dir& dir) {
  write_meshes(dir);
  OpenOptions create;
  create.create = true;
  auto db = Database::open(dir / "r.db", create).value();
  db->ingest({dir.path.string()}, small()).value();
  REQUIRE(db->classify("kinds", kinds()).ok());
  RecomputeOptions ro;
  ro.threads = 2;
  REQUIRE(db->recompute(ro).ok());
  return db;
}

}  // namespace

TEST_CASE("stored meshes, regions and descriptors read back exactly as computed") {
  Dir dir;
  auto db = build(dir);
  const Mesh file = read_mesh(dir / "k1.off").value();
  StoredMesh m = db->mesh("k1").value();
  CHECK(m.name == "k1");
  CHECK(m.mesh.vertices == file.vertices);
  CHECK(m.mesh.triangles == file.triangles);
  const SurfaceFrame f = surface_frame(file).value();
  CHECK(m.frame.radius_max == doctest::Approx(f.radius_max));
  CHECK(m.frame.area == doctest::Approx(f.area));
  CHECK(db->mesh(m.id).value().name == "k1");
  CHECK(db->mesh("nope").status().code() == ErrorCode::not_found);
  CHECK(db->mesh(std::int64_t(9999)).status().code() == ErrorCode::not_found);

  StoredRegions r = db->regions("k1").value();
  REQUIRE(r.region_ids.size() == 6);
  CHECK(r.fresh);
  CHECK(r.scales == std::vector<double>{0.5, 1.0});
  // The same centres and descriptors as describing the file again (describing is deterministic).
  DescribeOptions d;
  d.sampling.count = 6;
  d.scales = {0.5, 1.0};
  const MeshDescriptors again = describe_mesh(file, HarmonicShapeDescriptor(), d).value();
  for (std::size_t p = 0; p < 6; ++p) {
    CHECK(r.centres[p] == again.points[p].position);
    CHECK(r.normals[p] == again.points[p].normal);
  }
  StoredDescriptors all = db->descriptors("k1").value();
  REQUIRE(all.scale_indices == std::vector<std::size_t>{0, 1});
  CHECK(all.dimension == 512);
  CHECK(all.values == again.values);
  StoredDescriptors one = db->descriptors("k1", 0, 1.0).value();
  REQUIRE(one.scale_indices == std::vector<std::size_t>{1});
  CHECK(std::memcmp(one.at(0, 0), all.at(1, 0), 6 * 512 * sizeof(float)) == 0);
  CHECK(db->descriptors("k1", 0, 0.25).status().code() == ErrorCode::invalid_argument);
  CHECK(db->regions("k1", 42).status().code() == ErrorCode::not_found);

  // The bulk read: every fresh mesh's rows, grouped by mesh, equal the per-mesh reads.
  ScaleDescriptors bulk = db->scale_descriptors(1.0).value();
  REQUIRE(bulk.mesh_ids.size() == 7);
  REQUIRE(bulk.region_ids.size() == 7 * 6);
  CHECK(bulk.values.size() == 7 * 6 * 512);
  const DescriptorSet set = bulk.set();
  CHECK(set.meshes() == 7);
  CHECK(set.rows() == 42);
  const std::size_t k1 = std::size_t(std::find(bulk.mesh_ids.begin(), bulk.mesh_ids.end(), m.id) - bulk.mesh_ids.begin());
  REQUIRE(k1 < 7);
  CHECK(std::memcmp(bulk.values.data() + k1 * 6 * 512, one.values.data(), 6 * 512 * sizeof(float)) == 0);
  CHECK(std::vector<std::int64_t>(bulk.region_ids.begin() + std::ptrdiff_t(k1 * 6), bulk.region_ids.begin() + std::ptrdiff_t(k1 * 6 + 6)) ==
        r.region_ids);

  // Blobs through query() are their bytes.
  QueryResult q = db->query("SELECT d.value FROM descriptors d WHERE d.region_id = " + std::to_string(r.region_ids[2]) +
                            " AND d.scale_index = 1").value();
  REQUIRE(q.rows.size() == 1);
  REQUIRE(q.rows[0][0].type == QueryResult::Type::blob);
  REQUIRE(q.rows[0][0].bytes.size() == 512 * sizeof(float));
  CHECK(std::memcmp(q.rows[0][0].bytes.data(), one.at(0, 2), 512 * sizeof(float)) == 0);
}

TEST_CASE("scores and vertex maps read back as stored, with the run's freshness, stale ones only on request") {
  Dir dir;
  auto db = build(dir);
  ScoreQuery q;
  q.scale = 0.5;
  RegionScores s = db->region_scores("k2", q).value();
  CHECK(s.run.fresh);
  CHECK(s.run.state == "fresh");
  CHECK(s.run.method == "exact");
  CHECK(s.run.measure == "dcg");
  CHECK(s.run.sigma == doctest::Approx(0.1));
  REQUIRE(s.scores.size() == 6);
  // Equal to the stored rows.
  QueryResult rows = db->query("SELECT r.point_index, d.value FROM distinctions d JOIN regions r ON r.id = d.region_id "
                               "JOIN meshes m ON m.id = r.mesh_id WHERE m.name = 'k2' AND d.scale_index = 0 ORDER BY 1").value();
  REQUIRE(rows.rows.size() == 6);
  for (std::size_t p = 0; p < 6; ++p) {
    REQUIRE(s.scores[p].has_value());
    CHECK(*s.scores[p] == std::stod(rows.rows[p][1].text));
    CHECK(*s.scores[p] >= 0);
    CHECK(*s.scores[p] <= 1);
  }
  // A mesh alone in its class cannot be ranked: no values.
  RegionScores loner = db->region_scores("k6", q).value();
  for (const auto& v : loner.scores) CHECK_FALSE(v.has_value());

  // Vertex maps are computed when read (none stored by default); a recompute that stores them
  // stores the same bits, and reads then return the stored ones.
  CHECK(db->query("SELECT count(*) FROM vertex_maps").value().rows[0][0].text == "0");
  StoredVertexMap vm = db->vertex_map("k2", q).value();
  CHECK(vm.values.size() == db->mesh("k2").value().mesh.vertices.size());
  CHECK(std::count_if(vm.values.begin(), vm.values.end(), [](float x) { return std::isfinite(x) && x >= 0 && x <= 1; }) ==
        std::ptrdiff_t(vm.values.size()));
  {
    RecomputeOptions store;
    store.store_vertex_maps = true;
    RecomputeReport stored = db->recompute(store).value();
    CHECK_FALSE(stored.scores_were_fresh);  // the maps were missing: not fresh for a run that stores them
    CHECK(stored.scores_written == 0);
    CHECK(stored.vertex_maps_written == 7 * 2);
    CHECK(db->recompute(store).value().scores_were_fresh);
  }
  QueryResult blob = db->query("SELECT v.vertex_values FROM vertex_maps v JOIN meshes m ON m.id = v.mesh_id "
                               "WHERE m.name = 'k2' AND v.scale_index = 0").value();
  REQUIRE(blob.rows.size() == 1);
  REQUIRE(blob.rows[0][0].bytes.size() == vm.values.size() * sizeof(float));
  CHECK(std::memcmp(blob.rows[0][0].bytes.data(), vm.values.data(), blob.rows[0][0].bytes.size()) == 0);
  const std::vector<float> again = db->vertex_map("k2", q).value().values;
  REQUIRE(again.size() == vm.values.size());
  CHECK(std::memcmp(again.data(), vm.values.data(), again.size() * sizeof(float)) == 0);

  // The shared colour range: quantiles of every rankable score of the run at that scale
  // (nearest rank), equal to sorting the stored rows by hand.
  {
    QueryResult all = db->query("SELECT d.value FROM distinctions d WHERE d.scale_index = 0 AND d.value IS NOT NULL "
                                "ORDER BY 1").value();
    REQUIRE(all.rows.size() > 10);
    auto nth = [&](double f) { return std::stod(all.rows[std::size_t(std::llround(f * double(all.rows.size() - 1)))][0].text); };
    ScoreRange r = db->score_range(q).value();
    CHECK(r.count == all.rows.size());
    CHECK(r.lo == nth(0.05));
    CHECK(r.hi == nth(0.95));
    CHECK(r.lo < r.hi);
    ScoreRange whole = db->score_range(q, 0, 1).value();
    CHECK(whole.lo == nth(0));
    CHECK(whole.hi == nth(1));
    CHECK(db->score_range(q, 0.9, 0.1).status().code() == ErrorCode::invalid_argument);
    CHECK(db->score_range(q, -0.1, 0.5).status().code() == ErrorCode::invalid_argument);
    ScoreQuery missing = q;
    missing.scale = 3.0;
    CHECK(db->score_range(missing).status().code() == ErrorCode::invalid_argument);
  }

  // Errors: no such mesh, scale, measure's run.
  CHECK(db->region_scores("nope", q).status().code() == ErrorCode::not_found);
  ScoreQuery bad = q;
  bad.scale = 2.0;
  CHECK(db->region_scores("k2", bad).status().code() == ErrorCode::invalid_argument);
  ScoreQuery other = q;
  other.measure = Measure::nearest_neighbor;
  CHECK(db->region_scores("k2", other).status().code() == ErrorCode::not_found);

  // A relabel makes the run stale: refused, or served marked stale when allowed.
  REQUIRE(db->relabel("kinds", "k0", "cup").ok());
  Result<RegionScores> refused = db->region_scores("k2", q);
  CHECK(refused.status().code() == ErrorCode::stale);
  CHECK(refused.status().message().find("classification changed") != std::string::npos);
  CHECK(db->vertex_map("k2", q).status().code() == ErrorCode::stale);
  ScoreQuery lenient = q;
  lenient.allow_stale = true;
  RegionScores old = db->region_scores("k2", lenient).value();
  CHECK_FALSE(old.run.fresh);
  CHECK(old.run.state == "stale: classification changed");
  CHECK(old.scores == s.scores);
  REQUIRE(db->recompute().ok());
  CHECK(db->region_scores("k2", q).value().run.fresh);

  // A run that stores no maps: computed when read, from that run's scores; a run without
  // scores at the scale asked has no map.
  RecomputeOptions no_maps;
  no_maps.measure = Measure::nearest_neighbor;
  REQUIRE(db->recompute(no_maps).ok());
  CHECK(db->region_scores("k2", other).ok());
  CHECK(db->query("SELECT count(*) FROM vertex_maps v JOIN distinction_runs r ON r.id = v.run_id WHERE r.measure = 'nn'")
            .value().rows[0][0].text == "0");
  {
    const StoredVertexMap nn = db->vertex_map("k2", other).value();
    const RegionScores rs = db->region_scores("k2", other).value();
    std::vector<double> layer;
    for (const auto& x : rs.scores) layer.push_back(x ? *x : std::nan(""));
    const std::vector<float> by_hand =
        vertex_map(db->mesh("k2").value().mesh, rs.centres, layer, 0.1 * db->mesh("k2").value().frame.radius_max).value();
    REQUIRE(nn.values.size() == by_hand.size());
    CHECK(std::memcmp(nn.values.data(), by_hand.data(), by_hand.size() * sizeof(float)) == 0);
  }

  // Reads work on a database opened read-only.
  db.reset();
  OpenOptions ro;
  ro.read_only = true;
  auto reader = Database::open(dir / "r.db", ro).value();
  CHECK(reader->region_scores("k2", q).value().run.fresh);
  CHECK(reader->scale_descriptors(0.5).value().mesh_ids.size() == 7);
}

TEST_CASE("ingest remembers the parameter set the database was made with") {
  Dir dir;
  write_meshes(dir);
  OpenOptions create;
  create.create = true;
  auto db = Database::open(dir / "p.db", create).value();
  IngestOptions first;
  first.points = 5;
  IngestReport a = db->ingest({dir / "k0.off"}, first).value();
  CHECK(a.parameter_set_created);
  CHECK(a.parameter_sets_before == 0);
  // No sampling options: the stored set (5 points), not the compiled default.
  IngestReport b = db->ingest({dir / "k1.off"}).value();
  CHECK_FALSE(b.parameter_set_created);
  CHECK(b.parameter_set_id == a.parameter_set_id);
  CHECK(db->status().value().parameter_sets.size() == 1);
  CHECK(db->regions("k1").value().region_ids.size() == 5);
  // One option given: the others still come from the stored set.
  IngestOptions seeded;
  seeded.seed = 7;
  IngestReport c = db->ingest({dir / "k2.off"}, seeded).value();
  CHECK(c.parameter_set_created);
  CHECK(c.parameter_sets_before == 1);
  StoreStatus st = db->status().value();
  REQUIRE(st.parameter_sets.size() == 2);
  CHECK(st.parameter_sets[1].points == 5);
  CHECK(st.parameter_sets[1].seed == 7);
  CHECK(st.parameter_sets[1].scales == st.parameter_sets[0].scales);
  // Several sets: which one must be said.
  Result<IngestReport> ambiguous = db->ingest({dir / "k3.off"});
  CHECK(ambiguous.status().code() == ErrorCode::invalid_argument);
  CHECK(ambiguous.status().message().find("parameter sets") != std::string::npos);
  IngestOptions chosen;
  chosen.parameter_set = a.parameter_set_id;
  IngestReport d = db->ingest({dir / "k3.off"}, chosen).value();
  CHECK(d.parameter_set_id == a.parameter_set_id);
  CHECK_FALSE(d.parameter_set_created);
  chosen.parameter_set = 99;
  CHECK(db->ingest({dir / "k4.off"}, chosen).status().code() == ErrorCode::not_found);
  // Limits are the engine's one limit.
  IngestOptions huge;
  huge.parameter_set = a.parameter_set_id;
  huge.points = kMaxRegionPoints + 1;
  CHECK(db->ingest({dir / "k4.off"}, huge).status().code() == ErrorCode::invalid_argument);
}
