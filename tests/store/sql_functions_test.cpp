// SQL functions (distinct/sql_functions.h) through the library's own query path (Database::
// query, with its authorizer): hsd_distance and hsd_norm against sums by hand,
// similar_regions against the exhaustive nearest descriptors, retrieve against
// Database::retrieve, and every bad argument an SQL error, never a crash.
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>

#include "distinct/sql_functions.h"
#include "distinct/store.h"
#include "distinct/synth.h"
#include "scratch_dir.h"

using namespace distinct;

namespace {

struct Dir : ScratchDir {
  Dir() : ScratchDir("distinct_sqlfn_test") {}
};

// Nine meshes in three kinds (file i is "s<i>.off"), 8 points, two scales.
std::unique_ptr<Database> build(const Dir& dir) {
  const char* kinds[] = {"mug", "cup", "torus"};
  std::string list;
  for (int i = 0; i < 9; ++i) {
    const double a = 0.8 + 0.04 * i;
    Mesh m = synth::scaled(synth::example(kinds[i % 3]).value(), {a, 1.0, 2.0 - a});
    REQUIRE(write_off(m, dir / ("s" + std::to_string(i) + ".off")).ok());
    list += "s" + std::to_string(i) + " " + kinds[i % 3] + "\n";
  }
  OpenOptions create;
  create.create = true;
  auto db = Database::open(dir / "f.db", create).value();
  IngestOptions o;
  o.points = 8;
  o.scales = std::vector<double>{0.5, 1.0};
  db->ingest({dir.path.string()}, o).value();
  REQUIRE(db->classify("kinds", parse_class_list(list, "kinds").value()).ok());
  REQUIRE(db->recompute().ok());
  return db;
}

std::vector<float> floats(const std::vector<unsigned char>& blob) {
  std::vector<float> v(blob.size() / 4);
  std::memcpy(v.data(), blob.data(), v.size() * 4);
  return v;
}

std::string error_of(Database& db, const std::string& sql) {
  Result<QueryResult> r = db.query(sql);
  REQUIRE_FALSE(r.ok());
  return r.status().message();
}

}  // namespace

TEST_CASE("hsd_distance and hsd_norm equal the sums by hand, NULL on NULL, errors on bad blobs") {
  Dir dir;
  auto db = build(dir);
  QueryResult r = db->query("SELECT a.value, b.value, hsd_distance(a.value, b.value), hsd_norm(a.value) FROM descriptors a, "
                            "descriptors b WHERE a.region_id = 3 AND b.region_id = 20 AND a.scale_index = 1 AND "
                            "b.scale_index = 1").value();
  REQUIRE(r.rows.size() == 1);
  const std::vector<float> a = floats(r.rows[0][0].bytes), b = floats(r.rows[0][1].bytes);
  REQUIRE(a.size() == 512);
  double d = 0, n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d += (double(a[i]) - b[i]) * (double(a[i]) - b[i]), n += double(a[i]) * a[i];
  CHECK(r.rows[0][2].real == doctest::Approx(std::sqrt(d)).epsilon(1e-12));
  CHECK(r.rows[0][3].real == doctest::Approx(std::sqrt(n)).epsilon(1e-12));
  CHECK(db->query("SELECT hsd_distance(NULL, x'00000000')").value().rows[0][0].type == QueryResult::Type::null);
  CHECK(error_of(*db, "SELECT hsd_distance(x'0000803f', x'0000803f00000000')").find("different lengths") != std::string::npos);
  CHECK(error_of(*db, "SELECT hsd_norm(x'000080')").find("not a whole number of float32") != std::string::npos);
  CHECK(error_of(*db, "SELECT hsd_norm('text')").find("must be a blob") != std::string::npos);
  CHECK(error_of(*db, "SELECT hsd_distance(x'00')").find("wrong number of arguments") != std::string::npos);
  CHECK(db->query("SELECT hsd_distance(x'0000803f', x'00000040')").value().rows[0][0].real == 1.0);
}

TEST_CASE("similar_regions returns the exhaustive nearest descriptors of other meshes, in order") {
  Dir dir;
  auto db = build(dir);
  for (double scale : {0.5, 1.0}) {
    ScaleDescriptors sd = db->scale_descriptors(scale).value();
    std::map<std::int64_t, std::string> names;
    const QueryResult ids = db->query("SELECT id, name FROM meshes").value();
    for (const auto& row : ids.rows) names[row[0].integer] = row[1].text;
    const std::size_t dim = sd.dimension, points = sd.points;
    for (std::size_t q : {std::size_t(0), std::size_t(13), std::size_t(45)}) {
      const std::int64_t region = sd.region_ids[q];
      const std::size_t own = q / points;
      // By hand: every other mesh's rows, by exact distance, ties by region id.
      std::vector<std::pair<double, std::int64_t>> expect;
      for (std::size_t i = 0; i < sd.region_ids.size(); ++i) {
        if (i / points == own) continue;
        double s = 0;
        for (std::size_t c = 0; c < dim; ++c) {
          const double e = double(sd.values[q * dim + c]) - sd.values[i * dim + c];
          s += e * e;
        }
        expect.emplace_back(std::sqrt(s), sd.region_ids[i]);
      }
      std::sort(expect.begin(), expect.end());
      const std::string sql = "SELECT rank, region_id, mesh, point_index, distance, method FROM similar_regions(" +
                              std::to_string(region) + ", 7, " + std::to_string(scale) + ")";
      QueryResult r = db->query(sql).value();
      REQUIRE(r.rows.size() == 7);
      for (std::size_t j = 0; j < 7; ++j) {
        CHECK(r.rows[j][0].integer == std::int64_t(j + 1));
        CHECK(r.rows[j][1].integer == expect[j].second);
        CHECK(r.rows[j][4].real == doctest::Approx(expect[j].first).epsilon(1e-12));
        CHECK(r.rows[j][5].text == "exact");
        CHECK(r.rows[j][2].text != names[sd.mesh_ids[own]]);  // never its own mesh
      }
      // The point index and mesh are the region's.
      QueryResult check = db->query("SELECT m.name, r.point_index FROM regions r JOIN meshes m ON m.id = r.mesh_id WHERE r.id = " +
                                    std::to_string(r.rows[0][1].integer)).value();
      CHECK(check.rows[0][0].text == r.rows[0][2].text);
      CHECK(check.rows[0][1].integer == r.rows[0][3].integer);
      // include_own: the region itself comes first, at distance 0.
      QueryResult with_own = db->query("SELECT region_id, distance FROM similar_regions WHERE region = " +
                                       std::to_string(region) + " AND k = 2 AND scale = " + std::to_string(scale) +
                                       " AND include_own = 1").value();
      CHECK(with_own.rows[0][0].integer == region);
      CHECK(with_own.rows[0][1].real == 0.0);
    }
  }
  // The default scale is the parameter set's smallest; k beyond the rows returns them all.
  const std::int64_t region = db->scale_descriptors(0.5).value().region_ids[0];
  auto texts = [&](const std::string& sql) {
    std::vector<std::string> out;
    const QueryResult result = db->query(sql).value();
    for (const auto& row : result.rows)
      for (const auto& v : row) out.push_back(v.text);
    return out;
  };
  CHECK(texts("SELECT * FROM similar_regions(" + std::to_string(region) + ", 3)") ==
        texts("SELECT * FROM similar_regions(" + std::to_string(region) + ", 3, 0.5)"));
  CHECK(db->query("SELECT count(*) FROM similar_regions(" + std::to_string(region) + ", 5000)").value().rows[0][0].integer ==
        8 * 8);
}

TEST_CASE("similar_regions and retrieve refuse bad arguments with SQL errors") {
  Dir dir;
  auto db = build(dir);
  CHECK(error_of(*db, "SELECT * FROM similar_regions(99999, 5)").find("no region with id 99999") != std::string::npos);
  CHECK(error_of(*db, "SELECT * FROM similar_regions(1, 0)").find("k must be 1 to 10000") != std::string::npos);
  CHECK(error_of(*db, "SELECT * FROM similar_regions(1, 10001)").find("k must be 1 to 10000") != std::string::npos);
  CHECK(error_of(*db, "SELECT * FROM similar_regions('x', 5)").find("region (a region id) must be an integer") != std::string::npos);
  CHECK(error_of(*db, "SELECT * FROM similar_regions(1, 5, 0.7)").find("is not one of parameter set") != std::string::npos);
  CHECK(error_of(*db, "SELECT * FROM similar_regions(1, 5, 'big')").find("scale must be a number") != std::string::npos);
  // A missing argument is named (SQLite's own message was "no query solution").
  CHECK(error_of(*db, "SELECT * FROM similar_regions").find("the region argument is missing") != std::string::npos);
  CHECK(error_of(*db, "SELECT * FROM similar_regions(1)").find("the k argument is missing") != std::string::npos);
  CHECK(error_of(*db, "SELECT * FROM similar_regions WHERE region = 1").find("the k argument is missing") != std::string::npos);
  CHECK(error_of(*db, "SELECT * FROM retrieve()").find("the query argument is missing") != std::string::npos);
  CHECK(error_of(*db, "SELECT * FROM retrieve WHERE top = 3").find("the query argument is missing") != std::string::npos);
  // ... and a join still puts the table that gives the argument first.
  CHECK(db->query("SELECT count(*) FROM regions r, similar_regions(r.id, 2) WHERE r.id < 3").ok());
  for (const char* bad : {"2", "-1", "7"}) {
    CHECK(error_of(*db, std::string("SELECT * FROM similar_regions(1, 5, NULL, ") + bad + ")").find("include_own must be 0 or 1") !=
          std::string::npos);
    CHECK(error_of(*db, std::string("SELECT * FROM similar_regions(1, 5, NULL, 0, ") + bad + ")").find("exact must be 0 or 1") !=
          std::string::npos);
  }
  // NULL for the method is the default, so that the classification can be given after it.
  CHECK(db->query("SELECT * FROM retrieve('s1', 3, 5, NULL, 'kinds')").ok());
  // A NaN or infinite descriptor is an error, not a NULL (the answer for a NULL argument).
  CHECK(error_of(*db, "SELECT hsd_norm(x'0000c07f')").find("not finite") != std::string::npos);
  CHECK(error_of(*db, "SELECT hsd_distance(x'0000807f', x'00000000')").find("not finite") != std::string::npos);
  CHECK(error_of(*db, "SELECT * FROM retrieve(3)").find("mesh name") != std::string::npos);
  CHECK(error_of(*db, "SELECT * FROM retrieve('nope')").find("nope") != std::string::npos);
  CHECK(error_of(*db, "SELECT * FROM retrieve('s1', 0)").find("k_points must be 1 to 64") != std::string::npos);
  CHECK(error_of(*db, "SELECT * FROM retrieve('s1', 3, -1)").find("top must be") != std::string::npos);
  CHECK(error_of(*db, "SELECT * FROM retrieve('s1', 3, 5, 'best')").find("no selection method named 'best'") != std::string::npos);
  // A stale run is an error, never served: a relabel makes the distinction stale.
  REQUIRE(db->relabel("kinds", "s0", "cup").ok());
  CHECK(error_of(*db, "SELECT * FROM retrieve('s1')").find("stale") != std::string::npos);
  CHECK(error_of(*db, "SELECT * FROM retrieve('s1', 3, 5, 'distinction', NULL, 2)").find("stale must be 0 or 1") != std::string::npos);
  CHECK(error_of(*db, "SELECT * FROM retrieve('s1', 3, 5, 'distinction', NULL, 0)").find("stale") != std::string::npos);
  // ... unless the query asks for stale results: the stale run's scores, as Database::retrieve
  // serves them with allow_stale (and as named columns).
  RetrievalQuery q;
  q.top = 5;
  q.allow_stale = true;
  const RetrievalReport expect = db->retrieve("s1", q).value();
  for (const std::string sql : {"SELECT rank, mesh, cost FROM retrieve('s1', 3, 5, 'distinction', NULL, 1)",
                                "SELECT rank, mesh, cost FROM retrieve WHERE query = 's1' AND top = 5 AND stale = 1"}) {
    const QueryResult r = db->query(sql).value();
    REQUIRE(r.rows.size() == expect.results.size());
    for (std::size_t j = 0; j < r.rows.size(); ++j) {
      CHECK(r.rows[j][1].text == expect.results[j].mesh);
      CHECK(r.rows[j][2].real == doctest::Approx(expect.results[j].cost));
    }
  }
  q.allow_stale = false;
  CHECK(db->retrieve("s1", q).status().code() == ErrorCode::stale);
  // A mesh added since the run: allowed stale, it is a target whose regions have no score.
  REQUIRE(db->recompute().ok());
  std::filesystem::create_directories(dir.path / "late");
  REQUIRE(write_off(synth::example("mug").value(), (dir.path / "late" / "late.off").string()).ok());
  IngestOptions same;
  same.points = 8;
  same.scales = std::vector<double>{0.5, 1.0};
  REQUIRE(db->ingest({(dir.path / "late").string()}, same).value().added == 1);
  REQUIRE(db->relabel("kinds", "late", "cup").ok());
  CHECK(error_of(*db, "SELECT * FROM retrieve('s1')").find("stale") != std::string::npos);
  const QueryResult late = db->query("SELECT count(*) FROM retrieve('s1', 3, 0, 'distinction', NULL, 1) WHERE mesh = 'late'").value();
  CHECK(late.rows[0][0].integer == 1);
}

TEST_CASE("retrieve ranks as Database::retrieve does, and sees a changed database") {
  Dir dir;
  auto db = build(dir);
  RetrievalQuery q;
  q.top = 5;
  RetrievalReport expect = db->retrieve("s4", q).value();
  QueryResult r = db->query("SELECT rank, mesh, class, cost FROM retrieve('s4', 3, 5)").value();
  REQUIRE(r.rows.size() == expect.results.size());
  for (std::size_t j = 0; j < r.rows.size(); ++j) {
    CHECK(r.rows[j][0].integer == std::int64_t(j + 1));
    CHECK(r.rows[j][1].text == expect.results[j].mesh);
    CHECK(r.rows[j][2].text == expect.results[j].class_name);
    CHECK(r.rows[j][3].real == doctest::Approx(expect.results[j].cost).epsilon(1e-12));
  }
  // With a second classification the default is ambiguous: it must be named.
  REQUIRE(db->classify("halves", parse_class_list("s0 a\ns1 a\ns2 a\ns3 a\ns4 b\ns5 b\ns6 b\ns7 b\ns8 b\n", "halves").value()).ok());
  REQUIRE(db->recompute().ok() == false);  // several classifications: recompute wants one named
  RecomputeOptions halves;
  halves.classification = "halves";
  REQUIRE(db->recompute(halves).ok());
  CHECK(error_of(*db, "SELECT * FROM retrieve('s4')").find("classification") != std::string::npos);
  CHECK(db->query("SELECT class FROM retrieve('s4', 3, 1, 'distinction', 'halves')").value().rows[0][0].text.size() == 1);
  CHECK(db->query("SELECT class FROM retrieve('s4', 3, 1, 'distinction', 'kinds')").value().rows[0][0].text.size() > 1);
  CHECK(error_of(*db, "SELECT * FROM retrieve('s4', 3, 1, 'distinction', 7)").find("classification must be text") !=
        std::string::npos);
  // Another K and method, and the function's own cache dropped after a change to the file.
  CHECK(db->query("SELECT count(*) FROM retrieve('s4', 1, 0, 'random', 'kinds')").value().rows[0][0].integer == 8);
  REQUIRE(db->remove({"s8"}).ok());
  RecomputeOptions kinds;
  kinds.classification = "kinds";
  REQUIRE(db->recompute(kinds).ok());
  CHECK(db->query("SELECT count(*) FROM retrieve('s4', 3, 0, 'distinction', 'kinds')").value().rows[0][0].integer == 7);
}

TEST_CASE("similar_regions answers from the stored FLANN index when it covers the descriptors, exactly otherwise") {
  Dir dir;
  auto db = build(dir);
  const std::int64_t region = db->scale_descriptors(1.0).value().region_ids[20];
  const std::string exact_sql = "SELECT region_id, distance, method FROM similar_regions WHERE region = " +
                                std::to_string(region) + " AND k = 6 AND scale = 1 AND exact = 1";
  const std::string sql = "SELECT region_id, distance, method FROM similar_regions(" + std::to_string(region) + ", 6, 1)";
  // No index yet: exact.
  CHECK(db->query(sql).value().rows[0][2].text == "exact");
  // An approximate run builds and stores the index: now it answers, and on 72 points its
  // search visits every leaf, so the answer is the exhaustive one.
  RecomputeOptions approx;
  approx.approximate = true;
  approx.neighbors = 16;
  REQUIRE(db->recompute(approx).ok());
  const QueryResult by_index = db->query(sql).value(), by_scan = db->query(exact_sql).value();
  REQUIRE(by_index.rows.size() == 6);
  REQUIRE(by_scan.rows.size() == 6);
  for (std::size_t j = 0; j < 6; ++j) {
    CHECK(by_index.rows[j][2].text == "index");
    CHECK(by_scan.rows[j][2].text == "exact");
    CHECK(by_index.rows[j][0].integer == by_scan.rows[j][0].integer);
    CHECK(by_index.rows[j][1].real == by_scan.rows[j][1].real);
  }
  // include_own through the index too: the region itself first.
  CHECK(db->query("SELECT region_id, method FROM similar_regions(" + std::to_string(region) + ", 1, 1, 1)").value().rows[0][0]
            .integer == region);
  // A mesh added since the index was built: the index no longer covers the descriptors, so
  // the answer is a scan again (never a search of an index that misses the new mesh).
  Mesh extra = synth::scaled(synth::example("mug").value(), {1.1, 0.9, 1.0});
  std::filesystem::create_directories(dir.path / "extra");
  REQUIRE(write_off(extra, (dir.path / "extra" / "t9.off").string()).ok());
  IngestOptions o;
  o.points = 8;
  o.scales = std::vector<double>{0.5, 1.0};
  db->ingest({(dir.path / "extra").string()}, o).value();
  const QueryResult after = db->query(sql).value();
  CHECK(after.rows[0][2].text == "exact");
}
