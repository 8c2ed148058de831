// The FLANN index (issue 4): recall against brute force, lazy removal, additions, save and
// load; damaged streams refused before FLANN reads them (FLANN terminates the process on a
// bad one); and in the store: the index persists, follows added and removed meshes, is
// rebuilt when damaged or when its parameters change, and approximate distinction with
// exhaustive neighbour lists equals the exact one.
#include <doctest/doctest.h>

#include <fstream>
#include <sstream>
#include <sqlite3.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <set>

#include "distinct/ann.h"
#include "distinct/store.h"
#include "distinct/synth.h"
#include "clustered.h"
#include "flann_framing.h"
#include "scratch_dir.h"
#include "util/random.h"

using namespace distinct;
namespace fs = std::filesystem;

namespace {

constexpr std::size_t kDim = 24;

// Clustered points: 30 centres, noise around them (structure FLANN can exploit).
std::vector<float> clustered(std::size_t n, std::uint64_t seed) { return test::clustered_points(n, kDim, 30, 0.3, seed); }

std::vector<std::size_t> brute_knn(const std::vector<float>& data, const float* q, std::size_t k,
                                   const std::set<std::size_t>& skip = {}) {
  std::vector<std::pair<float, std::size_t>> d;
  for (std::size_t i = 0; i < data.size() / kDim; ++i) {
    if (skip.count(i)) continue;
    float s = 0;
    for (std::size_t t = 0; t < kDim; ++t) s += (data[i * kDim + t] - q[t]) * (data[i * kDim + t] - q[t]);
    d.emplace_back(s, i);
  }
  std::partial_sort(d.begin(), d.begin() + std::ptrdiff_t(k), d.end());
  std::vector<std::size_t> out;
  for (std::size_t j = 0; j < k; ++j) out.push_back(d[j].second);
  return out;
}

AnnParams kmeans() {
  AnnParams p;
  p.branching = 8;
  return p;
}

}  // namespace

TEST_CASE("FLANN index: recall, removal, additions, and a save/load round trip") {
  const std::vector<float> data = clustered(2000, 3);
  AnnIndex index = AnnIndex::build(data, kDim, kmeans()).value();
  CHECK(index.points() == 2000);
  CHECK(index.live() == 2000);
  const std::size_t k = 10, nq = 100;
  std::vector<std::size_t> ids(nq * k);
  std::vector<float> dists(nq * k);
  const std::span<const float> queries(data.data(), nq * kDim);
  REQUIRE(index.knn(queries, k, 256, ids, dists).ok());
  std::size_t hits = 0;
  for (std::size_t q = 0; q < nq; ++q) {
    const std::vector<std::size_t> want = brute_knn(data, &data[q * kDim], k);
    for (std::size_t j = 0; j < k; ++j) hits += std::count(want.begin(), want.end(), ids[q * k + j]);
    CHECK(std::is_sorted(dists.begin() + std::ptrdiff_t(q * k), dists.begin() + std::ptrdiff_t((q + 1) * k)));
  }
  MESSAGE("recall at 256 checks: " << double(hits) / double(nq * k));
  CHECK(double(hits) / double(nq * k) > 0.9);

  // Removed points are never returned; added ones are found (each is its own nearest).
  std::set<std::size_t> removed;
  for (std::size_t i = 0; i < 2000; i += 7) {
    index.remove(i);
    removed.insert(i);
  }
  index.remove(0);      // again: ignored
  index.remove(99999);  // out of range: ignored
  CHECK(index.live() == 2000 - removed.size());
  const std::vector<float> extra = clustered(50, 4);
  REQUIRE(index.add(extra).ok());
  CHECK(index.points() == 2050);
  std::vector<std::size_t> ids2(50 * k);
  std::vector<float> d2(50 * k);
  REQUIRE(index.knn(extra, k, 4000, ids2, d2).ok());
  for (std::size_t q = 0; q < 50; ++q) {
    CHECK(ids2[q * k] == 2000 + q);
    CHECK(d2[q * k] == 0.0f);
    for (std::size_t j = 0; j < k; ++j) CHECK(removed.count(ids2[q * k + j]) == 0);
  }

  // Round trip: the loaded index (vectors handed back in point order, removed ones of the
  // tree as built; removals marked again) answers exactly as before.
  const std::vector<std::uint8_t> saved = index.save().value();
  std::vector<float> dataset(data);
  dataset.insert(dataset.end(), extra.begin(), extra.end());
  AnnIndex loaded = AnnIndex::load(saved, dataset, kDim, kmeans(), 2000).value();
  CHECK(loaded.base_points() == 2000);
  CHECK(loaded.points() == 2050);
  CHECK(loaded.live() == 2050);
  for (std::size_t i : removed) loaded.remove(i);
  CHECK(loaded.live() == index.live());
  std::vector<std::size_t> a(nq * k), b(nq * k);
  std::vector<float> da(nq * k), db(nq * k);
  REQUIRE(index.knn(queries, k, 256, a, da).ok());
  REQUIRE(loaded.knn(queries, k, 256, b, db, 1).ok());
  CHECK(a == b);
  CHECK(da == db);

  // A kd-tree is built and searched, but never read back (its build is not reproducible and
  // its stream is not checked).
  {
    const AnnParams kd{AnnParams::Kind::kdtree, 8, 5, 4};
    const std::vector<float> few = clustered(48, 6);
    AnnIndex built = AnnIndex::build(few, kDim, kd).value();
    CHECK(AnnIndex::load(built.save().value(), few, kDim, kd, 48).status().code() == ErrorCode::not_supported);
  }
  // Adding to a loaded index (FLANN 1.9.2's own addPoints crashes there for k-means): added
  // points are found, removed added ones are not.
  for (AnnParams p : {kmeans()}) {
    const std::vector<float> few = clustered(48, 6);
    AnnIndex built = AnnIndex::build(few, kDim, p).value();
    AnnIndex again = AnnIndex::load(built.save().value(), few, kDim, p, 48).value();
    const std::vector<float> more = clustered(200, 7);
    REQUIRE(again.add(more).ok());
    std::vector<std::size_t> one(1);
    std::vector<float> dist(1);
    REQUIRE(again.knn(std::span<const float>(more).subspan(100 * kDim, kDim), 1, 10000, one, dist).ok());
    CHECK(one[0] == 48 + 100);
    again.remove(48 + 100);
    REQUIRE(again.knn(std::span<const float>(more).subspan(100 * kDim, kDim), 1, 10000, one, dist).ok());
    CHECK(one[0] != 48 + 100);
    CHECK(again.live() == 48 + 199);
  }

  // Bad arguments are errors, not crashes.
  CHECK(index.knn(queries, 0, 256, a, da).code() == ErrorCode::invalid_argument);
  std::vector<std::size_t> small(3);
  CHECK(index.knn(queries, k, 256, small, da).code() == ErrorCode::invalid_argument);
  CHECK(AnnIndex::build({}, kDim, kmeans()).status().code() == ErrorCode::invalid_argument);
  AnnParams bad;
  bad.branching = 1;
  CHECK(AnnIndex::build(data, kDim, bad).status().code() == ErrorCode::invalid_argument);
}

TEST_CASE("removing points changes only the lists that held them, and a merged list equals a new search") {
  // Few checks: the search is approximate, so what FLANN visits matters.
  const std::vector<float> data = clustered(1500, 11);
  const std::vector<float> queries = clustered(300, 12);
  const std::size_t k = 12, nq = 300;
  AnnIndex index = AnnIndex::build(data, kDim, kmeans()).value();
  std::vector<std::size_t> before(nq * k);
  std::vector<float> dist(nq * k);
  REQUIRE(index.knn(queries, k, 24, before, dist, 1).ok());
  // Remove tree points, add points beside the tree, remove one of those too.
  std::set<std::size_t> removed;
  for (std::size_t i = 3; i < 1500; i += 37) removed.insert(i);
  for (std::size_t i : removed) index.remove(i);
  const std::vector<float> extra = clustered(40, 13);
  REQUIRE(index.add(extra).ok());
  index.remove(1500 + 5);
  std::vector<std::size_t> now(nq * k);
  std::vector<float> now_dist(nq * k);
  REQUIRE(index.knn(queries, k, 24, now, now_dist, 2).ok());
  std::size_t kept = 0, held = 0, changed = 0;
  for (std::size_t q = 0; q < nq; ++q) {
    const auto row = std::span<const std::size_t>(before).subspan(q * k, k);
    if (std::any_of(row.begin(), row.end(), [&](std::size_t id) { return removed.count(id) > 0; })) {
      ++held;
      continue;
    }
    // Not holding a removed point: the old list merged with the added points is the new search.
    std::vector<std::size_t> merged(row.begin(), row.end());
    REQUIRE(index.merge(std::span<const float>(queries).subspan(q * kDim, kDim), k, 1500, merged, 1).ok());
    CHECK(merged == std::vector<std::size_t>(now.begin() + std::ptrdiff_t(q * k), now.begin() + std::ptrdiff_t((q + 1) * k)));
    changed += !std::equal(row.begin(), row.end(), merged.begin());
    ++kept;
  }
  MESSAGE(kept << " lists merged (" << changed << " took an added point), " << held << " held a removed point");
  CHECK(kept > 100);
  CHECK(changed > 0);
  CHECK(changed < kept);
  CHECK(held > 0);
  // Added points do enter lists (each is its own nearest), and the removed one never.
  std::vector<std::size_t> own(40 * k);
  std::vector<float> own_dist(40 * k);
  REQUIRE(index.knn(extra, k, 24, own, own_dist).ok());
  for (std::size_t q = 0; q < 40; ++q) {
    if (q != 5) CHECK(own[q * k] == 1500 + q);
    for (std::size_t j = 0; j < k; ++j) CHECK(own[q * k + j] != 1500 + 5);
  }
  // Bad arguments: a `from` inside the tree, a list holding a point from `from` on, sizes.
  std::vector<std::size_t> one(before.begin(), before.begin() + std::ptrdiff_t(k));
  const auto q0 = std::span<const float>(queries).first(kDim);
  CHECK(index.merge(q0, k, 100, one).code() == ErrorCode::invalid_argument);
  one[0] = 1500 + 1;
  CHECK(index.merge(q0, k, 1500, one).code() == ErrorCode::invalid_argument);
  CHECK(index.merge(q0, k, 1500, std::span<std::size_t>(one).first(3)).code() == ErrorCode::invalid_argument);
}

TEST_CASE("a k-means build is reproducible: the same points give the same bytes") {
  const std::vector<float> data = clustered(3000, 11);
  const std::vector<std::uint8_t> a = AnnIndex::build(data, kDim, kmeans()).value().save().value();
  const std::vector<std::uint8_t> b = AnnIndex::build(data, kDim, kmeans()).value().save().value();
  CHECK(a.size() > 1000);
  CHECK(a == b);
}

TEST_CASE("a damaged index stream with a sound LZ4 framing is an error, never a crash") {
  // A small tree (branching 4 over 64 points: several levels) in one block; each 4-byte word
  // of what FLANN reads is overwritten in turn with values that break counts and point
  // numbers, the stream compressed again (so only the checks after LZ4 can refuse it).
  const std::size_t n = 64;
  const std::vector<float> data = clustered(n, 21);
  AnnParams p = kmeans();
  p.branching = 4;
  const std::vector<std::uint8_t> good = AnnIndex::build(data, kDim, p).value().save().value();
  const auto parts = test::split_flann(good);
  REQUIRE(parts.has_value());
  REQUIRE(test::join_flann(*parts).size() > 0);
  REQUIRE(AnnIndex::load(test::join_flann(*parts), data, kDim, p, n).ok());
  const std::uint32_t values[] = {0xFFFFFFFFu, 0x7FFFFFFFu, std::uint32_t(n), 0u, 5u};
  std::map<std::string, int> why;
  int loaded = 0;
  for (std::size_t at = 0; at + 4 <= parts->body.size(); at += 4) {
    for (std::uint32_t v : values) {
      test::FlannParts bad = *parts;
      std::memcpy(bad.body.data() + at, &v, 4);
      Result<AnnIndex> r = AnnIndex::load(test::join_flann(bad), data, kDim, p, n);
      if (!r.ok()) {
        CHECK(r.status().code() == ErrorCode::corruption);
        ++why[r.status().message()];
        continue;
      }
      ++loaded;  // what loads (a pivot's or radius's value changed) searches without fault
      std::vector<std::size_t> ids(4);
      std::vector<float> d(4);
      CHECK(r->knn(std::span<const float>(data).first(kDim), 4, 64, ids, d).ok());
      for (std::size_t id : ids) CHECK((id < n || id == SIZE_MAX));
    }
  }
  for (const auto& [m, count] : why) MESSAGE(count << " x " << m);
  MESSAGE(loaded << " damaged streams loaded and searched");
  CHECK(why.size() >= 5);  // the checks on sizes, flags, children, leaves and the end all fire
  CHECK(loaded > 0);
  // Truncated bodies too.
  for (std::size_t cut : {std::size_t(1), std::size_t(8), parts->body.size() / 2}) {
    test::FlannParts bad = *parts;
    bad.body.resize(bad.body.size() - cut);
    CHECK(AnnIndex::load(test::join_flann(bad), data, kDim, p, n).status().code() == ErrorCode::corruption);
  }
}

TEST_CASE("a damaged or mismatched index stream is refused before FLANN reads it") {
  const std::vector<float> data = clustered(500, 5);
  const std::vector<std::uint8_t> good = AnnIndex::build(data, kDim, kmeans()).value().save().value();
  REQUIRE(AnnIndex::load(good, data, kDim, kmeans(), 500).ok());
  auto refused = [&](std::vector<std::uint8_t> bytes, std::vector<float> set, std::size_t dim, AnnParams p,
                     const std::string& why) {
    const std::size_t base = std::min<std::size_t>(500, set.size() / dim);
    Result<AnnIndex> r = AnnIndex::load(bytes, std::move(set), dim, p, base);
    CHECK(r.status().code() == ErrorCode::corruption);
    CHECK_MESSAGE(r.status().message().find(why) != std::string::npos, r.status().message());
  };
  refused({good.begin(), good.begin() + 20}, data, kDim, kmeans(), "shorter than its header");
  std::vector<std::uint8_t> sig = good;
  sig[0] = 'X';
  refused(sig, data, kDim, kmeans(), "bad signature");
  std::vector<std::uint8_t> version = good;
  std::memcpy(version.data() + 24, "0.1.0", 6);  // IndexHeaderStruct: signature[24], version[16]
  refused(version, data, kDim, kmeans(), "written by FLANN 0.1.0");
  AnnParams kd;
  kd.kind = AnnParams::Kind::kdtree;
  refused(good, data, kDim, kd, "another kind");
  refused(good, std::vector<float>(data.begin(), data.end() - kDim), kDim, kmeans(), "holds 500 points");
  refused(good, std::vector<float>(500 * 12), 12, kmeans(), "dimension");
  refused({good.begin(), good.begin() + 90}, data, kDim, kmeans(), "truncated");
}

namespace {

struct Dir : ScratchDir {
  Dir() : ScratchDir("distinct_ann_test") {}
};

// (mesh/point/scale) -> score of the runs whose method is LIKE `method`.
std::map<std::string, double> scores(Database& db, const std::string& method) {
  std::map<std::string, double> out;
  const QueryResult q = db.query("SELECT m.name || '/' || r.point_index || '/' || d.scale_index, d.value FROM distinctions d "
                                 "JOIN distinction_runs run ON run.id = d.run_id AND run.method LIKE '" + method + "' "
                                 "JOIN regions r ON r.id = d.region_id JOIN meshes m ON m.id = r.mesh_id")
                            .value();
  for (const auto& row : q.rows)
    out[row[0].text] = row[1].type == QueryResult::Type::null ? -1 : std::stod(row[1].text);
  return out;
}

}  // namespace

TEST_CASE("approximate recompute: the index persists, follows the meshes, is rebuilt when damaged") {
  Dir dir;
  detail::SplitMix64 rng(9);
  const char* kinds[] = {"mug", "cup", "torus"};
  std::vector<std::string> files;
  std::string cla;
  for (int i = 0; i < 9; ++i) {
    const double a = 0.8 + 0.4 * rng.uniform();
    const std::string f = dir / ("s" + std::to_string(i) + ".off");
    REQUIRE(write_off(synth::scaled(synth::example(kinds[i % 3]).value(), {a, a, 1.0}), f).ok());
    files.push_back(f);
    cla += "s" + std::to_string(i) + " " + kinds[i % 3] + "\n";
  }
  OpenOptions create;
  create.create = true;
  auto db = Database::open(dir / "a.db", create).value();
  IngestOptions io;
  io.points = 6;
  io.scales = std::vector<double>{0.5, 1.0};
  db->ingest(std::vector<std::string>(files.begin(), files.end() - 1), io).value();
  db->classify("kinds", parse_class_list(cla, "kinds").value()).value();

  // Exhaustive neighbour lists (every descriptor, every leaf checked): the approximate
  // scores are the exact ones.
  RecomputeOptions exact;
  exact.classification = "kinds";
  db->recompute(exact).value();
  const std::map<std::string, double> want = scores(*db, "exact");
  RecomputeOptions approx = exact;
  approx.approximate = true;
  approx.neighbors = 9 * 6;
  approx.checks = 10000;
  approx.ann.branching = 4;
  RecomputeReport r = db->recompute(approx).value();
  CHECK(r.ann_built == 2);
  CHECK(r.pairs_computed == 0);
  const std::map<std::string, double> got = scores(*db, "approx%");
  REQUIRE(got.size() == want.size());
  for (const auto& [key, v] : want) CHECK_MESSAGE(got.at(key) == doctest::Approx(v).epsilon(1e-9), key);
  auto count = [&](const std::string& sql) { return std::stoi(db->query(sql).value().rows[0][0].text); };
  CHECK(count("SELECT count(*) FROM ann_indexes") == 2);
  CHECK(count("SELECT count(*) FROM distinction_runs WHERE method LIKE 'approx%' AND neighbors = 54") == 1);
  // The exact run is still there, fresh, beside the approximate one; the view serves both
  // with their method, and compare_runs.sql compares them in this one database.
  CHECK(scores(*db, "exact") == want);
  CHECK(count("SELECT count(*) FROM distinction_status WHERE state = 'fresh'") == 2);
  CHECK(count("SELECT count(DISTINCT method) FROM region_distinctions") == 2);
  CHECK(count("SELECT count(*) FROM region_distinctions WHERE method = 'exact'") == int(want.size()));
  auto compare_runs = [&] {
    std::ifstream in(std::string(DISTINCT_TEST_FIXTURES) + "/../../sql/analysis/compare_runs.sql");
    std::stringstream text;
    text << in.rdbuf();
    std::string sql = text.str();
    REQUIRE(!sql.empty());
    for (const auto& [param, value] : {std::pair<std::string, std::string>{":cla", "'kinds'"}, {":measure", "NULL"}, {":a", "NULL"}, {":b", "NULL"}})
      for (std::size_t at; (at = sql.find(param)) != std::string::npos;) sql.replace(at, param.size(), value);
    sql = sql.substr(sql.find("WITH"));  // past the usage comment
    return db->query(sql).value();
  };
  {
    const QueryResult cmp = compare_runs();
    REQUIRE(cmp.rows.size() == 2);  // one row per scale
    for (const auto& row : cmp.rows) {
      CHECK(row[0].text == "exact");
      CHECK(row[1].text.rfind("approx", 0) == 0);
      CHECK(row[5].text == "0.0000");   // mean absolute difference
      CHECK(row[8].text == "1.0000");   // Spearman
    }
  }
  // Against a run that differs (3 neighbours: many ties and misses), the script's Spearman
  // (mean ranks for ties) equals one computed here.
  {
    RecomputeOptions few = approx;
    few.neighbors = 3;
    db->recompute(few).value();
    const QueryResult cmp = compare_runs();
    REQUIRE(cmp.rows.size() == 2);
    const std::map<std::string, double> other = [&] {
      std::map<std::string, double> out;
      const QueryResult q = db->query("SELECT m.name || '/' || r.point_index || '/' || d.scale_index, d.value FROM distinctions d "
                                      "JOIN distinction_runs run ON run.id = d.run_id AND run.neighbors = 3 "
                                      "JOIN regions r ON r.id = d.region_id JOIN meshes m ON m.id = r.mesh_id")
                                 .value();
      for (const auto& row : q.rows) out[row[0].text] = row[1].type == QueryResult::Type::null ? -1 : std::stod(row[1].text);
      return out;
    }();
    auto mean_ranks = [](const std::vector<double>& v) {
      std::vector<std::size_t> order(v.size());
      for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
      std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
      std::vector<double> rank(v.size());
      for (std::size_t i = 0; i < order.size();) {
        std::size_t j = i;
        while (j < order.size() && v[order[j]] == v[order[i]]) ++j;
        for (std::size_t k = i; k < j; ++k) rank[order[k]] = (double(i + 1) + double(j)) / 2;
        i = j;
      }
      return rank;
    };
    std::size_t tied = 0;
    for (const auto& row : cmp.rows) {
      std::vector<double> x, y;
      for (const auto& [key, a] : want)
        if (key.substr(key.rfind('/') + 1) == row[2].text && a >= 0 && other.at(key) >= 0) {
          x.push_back(a);
          y.push_back(other.at(key));
        }
      const std::vector<double> rx = mean_ranks(x), ry = mean_ranks(y);
      const double m = (double(x.size()) + 1) / 2;
      double sxy = 0, sxx = 0, syy = 0;
      for (std::size_t i = 0; i < x.size(); ++i) {
        sxy += (rx[i] - m) * (ry[i] - m);
        sxx += (rx[i] - m) * (rx[i] - m);
        syy += (ry[i] - m) * (ry[i] - m);
        tied += rx[i] != std::floor(rx[i]) || ry[i] != std::floor(ry[i]);
      }
      CHECK(std::stoul(row[4].text) == x.size());
      CHECK(std::fabs(std::stod(row[8].text) - sxy / std::sqrt(sxx * syy)) <= 6e-5);  // printed to 4 decimals
      CHECK(std::stod(row[8].text) < 0.9999);  // the runs do differ
    }
    CHECK(tied > 0);  // ties occur, so their handling is tested
  }
  // The view computes the fresh runs once, never per row: a correlated subquery may appear
  // only inside a materialized part of its plan.
  {
    const QueryResult plan = db->query("EXPLAIN QUERY PLAN SELECT count(*) FROM region_distinctions").value();
    std::map<std::string, std::pair<std::string, std::string>> node;  // id -> (parent, detail)
    for (const auto& row : plan.rows) node[row[0].text] = {row[1].text, row[3].text};
    std::size_t correlated = 0;
    for (const auto& [id, entry] : node) {
      if (entry.second.find("CORRELATED") == std::string::npos) continue;
      ++correlated;
      bool materialized = false;
      for (std::string up = entry.first; node.count(up) && !materialized; up = node[up].first)
        materialized = node[up].second.rfind("MATERIALIZE", 0) == 0;
      CHECK_MESSAGE(materialized, "per-row subquery in region_distinctions: " << entry.second);
    }
    CHECK(correlated >= 1);  // the fingerprint check is there, once per run
  }
  CHECK(db->recompute(approx).value().scores_were_fresh);

  // A new mesh: its descriptors are added to the stored indexes, nothing rebuilt.
  db->ingest({files.back()}, io).value();
  r = db->recompute(approx).value();
  CHECK(r.ann_built == 0);
  CHECK(r.ann_added == 6 * 2);
  // A removed one: its points are removed.
  db->remove({"s0"}).value();
  r = db->recompute(approx).value();
  CHECK(r.ann_built == 0);
  CHECK(r.ann_removed == 6 * 2);

  // A damaged index (bytes changed behind our back) is rebuilt, never handed to FLANN.
  db.reset();
  {
    sqlite3* raw = nullptr;
    REQUIRE(sqlite3_open((dir / "a.db").c_str(), &raw) == SQLITE_OK);
    REQUIRE(sqlite3_exec(raw, "UPDATE ann_indexes SET index_data = substr(index_data, 1, 200) || zeroblob(length(index_data) - 200) "
                              "WHERE scale_index = 0", nullptr, nullptr, nullptr) == SQLITE_OK);
    sqlite3_close(raw);
  }
  db = Database::open(dir / "a.db").value();
  db->ingest({files.front()}, io).value();  // something to recompute
  r = db->recompute(approx).value();
  // Scale 0: damaged. Scale 1: 12 points added since its build of 48 (more than 1/8).
  CHECK(r.ann_built == 2);
  REQUIRE(r.ann_build_reasons.size() == 2);
  CHECK(r.ann_build_reasons[0] == "damaged: checksum mismatch");
  CHECK(r.ann_build_reasons[1] == "points added since the build reached 1/8 of it");
  // Other index parameters: rebuilt, and the run is no longer fresh.
  approx.ann.branching = 3;
  r = db->recompute(approx).value();
  CHECK_FALSE(r.scores_were_fresh);
  CHECK(r.ann_built == 2);
  CHECK(r.ann_build_reasons[0].find("parameters changed") == 0);
  // Back to exact: the run is recomputed from profiles.
  r = db->recompute(exact).value();
  CHECK_FALSE(r.scores_were_fresh);
  CHECK(count("SELECT count(*) FROM distinction_runs WHERE method = 'exact'") == 1);
}

namespace {

// Runs `sql` on the database file through a connection of its own.
void exec_on(const std::string& path, const std::string& sql) {
  sqlite3* raw = nullptr;
  REQUIRE(sqlite3_open(path.c_str(), &raw) == SQLITE_OK);
  char* err = nullptr;
  const int rc = sqlite3_exec(raw, sql.c_str(), nullptr, nullptr, &err);
  CHECK_MESSAGE(rc == SQLITE_OK, (err ? err : ""));
  sqlite3_free(err);
  sqlite3_close(raw);
}

std::string neighbor_lists(Database& db) {
  std::string out;
  const QueryResult q =
      db.query("SELECT mesh_id, scale_index, search, hex(lists) FROM ann_neighbor_lists ORDER BY mesh_id, scale_index, search").value();
  for (const auto& row : q.rows)
    out += row[0].text + "/" + row[1].text + "/" + row[2].text + ":" + row[3].text + "\n";
  return out;
}

}  // namespace

TEST_CASE("approximate incremental steps (add, remove, relabel) equal a run of the same index without stored lists") {
  // Both stored kinds: FLANN's k-means tree, and faiss's IVF-PQ probing 2 of its 11 lists
  // (in release only: ~85 s under ASan, whose pass runs ann_ivfpq_test's index-level checks).
  AnnParams ann;
  ann.branching = 4;
  int checks = 16;
  SUBCASE("kmeans") {}
#if !defined(__SANITIZE_ADDRESS__)
  SUBCASE("ivfpq") {
    ann = AnnParams{};
    ann.kind = AnnParams::Kind::ivfpq;
    checks = 2;
  }
#endif
  Dir dir;
  const char* kinds[] = {"mug", "cup", "torus", "box"};
  std::vector<std::string> files;
  std::string cla;
  detail::SplitMix64 rng(21);
  for (int i = 0; i < 18; ++i) {
    const double a = 0.7 + 0.6 * rng.uniform(), b = 0.8 + 0.4 * rng.uniform();
    const std::string f = dir / ("s" + std::to_string(i) + ".off");
    REQUIRE(write_off(synth::scaled(synth::example(kinds[i % 4]).value(), {a, b, 1.0}), f).ok());
    files.push_back(f);
    cla += "s" + std::to_string(i) + " " + kinds[i % 4] + "\n";
  }
  const std::string path = dir / "a.db";
  OpenOptions create;
  create.create = true;
  auto db = Database::open(path, create).value();
  IngestOptions io;
  const std::size_t P = 24;
  io.points = P;
  io.scales = std::vector<double>{0.5, 1.0};
  db->ingest(std::vector<std::string>(files.begin(), files.begin() + 16), io).value();
  db->classify("kinds", parse_class_list(cla, "kinds").value()).value();
  // Few neighbours and few checks: the lists are approximate and short, so which points a
  // search visits, and which are removed, matter (at these settings the test fails if the
  // removed points' vectors are not kept, or if a reused region id passes for the old point).
  RecomputeOptions approx;
  approx.classification = "kinds";
  approx.approximate = true;
  approx.neighbors = 12;
  approx.checks = checks;
  approx.ann = ann;
  RecomputeReport r = db->recompute(approx).value();
  CHECK(r.ann_built == 2);
  CHECK(r.ann_lists_searched == 16 * P * 2);
  CHECK(db->query("SELECT count(*) FROM ann_neighbor_lists").value().rows[0][0].text == "32");
  CHECK(db->query("SELECT count(*) FROM ann_indexes WHERE algorithm = '" + ann.describe() + "'").value().rows[0][0].text == "2");

  // The same database without stored lists or run, recomputed: the same index, searched anew.
  int step = 0;
  auto same_as_fresh_search = [&](const std::string& what) {
    INFO(what);
    const std::string copy = dir / ("copy" + std::to_string(++step) + ".db");
    exec_on(path, "VACUUM INTO '" + copy + "'");
    exec_on(copy, "DELETE FROM ann_neighbor_lists; DELETE FROM distinction_runs WHERE method LIKE 'approx%'");
    auto fresh = Database::open(copy).value();
    const RecomputeReport f = fresh->recompute(approx).value();
    CHECK(f.ann_built == 0);
    CHECK(f.ann_lists_merged == 0);
    CHECK(f.ann_lists_kept == 0);
    CHECK(neighbor_lists(*fresh) == neighbor_lists(*db));
    const std::map<std::string, double> want = scores(*fresh, "approx%"), got = scores(*db, "approx%");
    CHECK(got.size() == want.size());
    CHECK(got == want);
  };
  same_as_fresh_search("from scratch");

  // Add: the new mesh's lists are searched, every other list merged with its points.
  db->ingest({files[16]}, io).value();
  r = db->recompute(approx).value();
  CHECK(r.ann_built == 0);
  CHECK(r.ann_added == P * 2);
  CHECK(r.ann_lists_searched == P * 2);
  CHECK(r.ann_lists_merged == 16 * P * 2);
  same_as_fresh_search("after an add");

  // Remove: only the lists that held one of its points are searched again.
  db->remove({"s2"}).value();
  r = db->recompute(approx).value();
  CHECK(r.ann_built == 0);
  CHECK(r.ann_removed == P * 2);
  CHECK(r.ann_lists_searched > 0);
  CHECK(r.ann_lists_searched < 16 * P * 2);
  CHECK(r.ann_lists_searched + r.ann_lists_merged + r.ann_lists_kept == 16 * P * 2);
  same_as_fresh_search("after a remove");

  // Relabel: nothing is searched; the scores of the classes it moves a mesh between change.
  const std::map<std::string, double> before = scores(*db, "approx%");
  REQUIRE(db->relabel("kinds", "s5", "torus").ok());
  r = db->recompute(approx).value();
  CHECK(r.ann_lists_searched == 0);
  CHECK(r.scores_written > 0);
  CHECK(scores(*db, "approx%") != before);
  same_as_fresh_search("after a relabel");

  // Remove the newest mesh and add another: SQLite gives the new regions the removed ones'
  // ids, which must not pass for the old points.
  db->remove({"s16"}).value();
  db->ingest({files[17]}, io).value();
  const std::string reused = db->query("SELECT count(*) FROM ann_removed_points a JOIN regions g ON g.id = a.region_id")
                                 .value().rows[0][0].text;
  CHECK(reused != "0");
  r = db->recompute(approx).value();
  CHECK(r.ann_built == 0);
  CHECK(r.ann_lists_searched >= P * 2);
  same_as_fresh_search("after a remove and an add that reuse region ids");

  // An index rebuild drops the lists of the old build: everything is searched.
  if (ann.kind == AnnParams::Kind::ivfpq) approx.ann.lists = 5;
  else approx.ann.branching = 3;
  r = db->recompute(approx).value();
  CHECK(r.ann_built == 2);
  CHECK(r.ann_lists_searched == 16 * P * 2);
  CHECK(db->query("SELECT count(*) FROM ann_removed_points").value().rows[0][0].text == "0");
  same_as_fresh_search("after a rebuild");
}
