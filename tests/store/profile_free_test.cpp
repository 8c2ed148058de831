// Exact distinction without stored profiles (docs/scale.md "Exact without profiles"; paper
// Sec. 3.3): a recompute over RecomputeOptions::profile_budget keeps only each region's
// class-mate distances and ranks, and its scores and kept ranks equal the profile path's bit
// for bit, from scratch and through every incremental step, at any tile size.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <numeric>

#include "distinct/profile_runner.h"
#include "distinct/store.h"
#include "distinction/relevant_ranks.h"
#include "scratch_dir.h"
#include "test_support.h"
#include "util/random.h"

using namespace distinct;
namespace fs = std::filesystem;

namespace {

struct Dir : ScratchDir {
  Dir() : ScratchDir("distinct_profile_free_test") {}
};

std::unique_ptr<Database> create(const std::string& path) {
  OpenOptions o;
  o.create = true;
  return Database::open(path, o).value();
}

// Every score (bits, NULL as "null") and every kept class-mate rank blob, by mesh name.
std::map<std::string, std::string> run_state(Database& db) {
  std::map<std::string, std::string> out;
  const QueryResult scores = db.query("SELECT m.name || '/' || rg.point_index || '/' || d.scale_index, "
                                      "coalesce(hex(CAST(d.value AS BLOB)) || ':' || printf('%!.17g', d.value), 'null') "
                                      "FROM distinctions d JOIN regions rg ON rg.id = d.region_id JOIN meshes m ON m.id = rg.mesh_id")
                                 .value();
  for (const auto& row : scores.rows) out[row[0].text] = row[1].text;
  const QueryResult ranks = db.query("SELECT m.name, hex(r.ranks) FROM run_ranks r JOIN meshes m ON m.id = r.mesh_id").value();
  for (const auto& row : ranks.rows) out["ranks " + row[0].text] = row[1].text;
  return out;
}

std::size_t profile_rows(Database& db) { return std::stoul(db.query("SELECT count(*) FROM profiles").value().rows[0][0].text); }

void check_same(Database& with, Database& without) {
  const auto a = run_state(with), b = run_state(without);
  REQUIRE(a.size() == b.size());
  std::size_t differ = 0;
  for (const auto& [k, v] : a)
    if (!b.count(k) || b.at(k) != v) {
      if (++differ <= 3) MESSAGE(k << ": " << v << " against " << (b.count(k) ? b.at(k) : std::string("none")));
    }
  CHECK(differ == 0);
  CHECK(profile_rows(without) == 0);
  MESSAGE(a.size() << " scores and rank rows compared, " << differ << " differ");
}

}  // namespace

TEST_CASE("exact without profiles equals the profile path bit for bit, from scratch and after add, remove, relabel") {
  Dir dir;
  // Nine meshes of three kinds and one of a class of its own (ties: the pure test below).
  detail::SplitMix64 rng(5);
  testing::write_kinds(dir.path, "s", 9, [&](int) {
    const double a = 0.8 + 0.4 * rng.uniform(), b = 0.8 + 0.4 * rng.uniform();
    return std::array<double, 3>{a, a, b};
  });
  testing::write_shape(dir / "alone.off", "torus", 1.3);
  testing::write_shape(dir / "extra.off", "cup", 0.9);
  testing::write_shape(dir / "extra2.off", "mug", 1.1);
  const std::string extra_lines = "alone single\n";
  std::vector<std::string> files{dir / "alone.off"};
  for (int i = 0; i < 9; ++i) files.push_back(dir / ("s" + std::to_string(i) + ".off"));
  for (std::size_t tile : {1u, 3u, 100u}) {
    CAPTURE(tile);
    auto with = create(dir / ("with" + std::to_string(tile) + ".db"));
    auto without = create(dir / ("without" + std::to_string(tile) + ".db"));
    RecomputeOptions keep, drop;
    keep.chunk_meshes = drop.chunk_meshes = drop.tile_meshes = tile;
    drop.profile_budget = 0;
    for (Database* db : {with.get(), without.get()}) {
      db->ingest(files, testing::small(5, 1)).value();  // one worker: mesh ids in file order in both
      db->classify("kinds", testing::kinds_of("s", {0, 1, 2, 3, 4, 5, 6, 7, 8}, {}, extra_lines)).value();
    }
    const RecomputeReport rw = with->recompute(keep).value(), rf = without->recompute(drop).value();
    CHECK(rw.profiles_stored);
    CHECK_FALSE(rf.profiles_stored);
    CHECK(rf.pairs_computed == rw.pairs_computed);
    check_same(*with, *without);
    // An unlabelled mesh joins and gets a label (every list changes), then a labelled one
    // joins (rows of its class counted again, the others re-scored from their kept ranks),
    // one leaves (the others re-scored), one moves (only the rows of the two classes it moves between).
    for (Database* db : {with.get(), without.get()}) db->ingest({dir / "extra.off"}, testing::small(5, 1)).value();
    with->recompute(keep).value();
    without->recompute(drop).value();
    check_same(*with, *without);
    for (Database* db : {with.get(), without.get()}) REQUIRE(db->relabel("kinds", "extra", "cup").ok());
    with->recompute(keep).value();
    without->recompute(drop).value();
    check_same(*with, *without);
    for (Database* db : {with.get(), without.get()}) {
      db->ingest({dir / "extra2.off"}, testing::small(5, 1)).value();
      REQUIRE(db->relabel("kinds", "extra2", "mug").ok());
    }
    with->recompute(keep).value();
    const RecomputeReport add = without->recompute(drop).value();
    CHECK(add.rows_rescored > 0);
    check_same(*with, *without);
    // A removal: every region re-scored from its kept ranks and its distances to the removed
    // mesh, computed from the descriptors `remove` kept (none left after the run).
    for (Database* db : {with.get(), without.get()}) db->remove({"s4"}).value();
    CHECK(without->query("SELECT count(*) FROM removed_descriptors").value().rows[0][0].text == "10");  // 5 points x 2 scales
    with->recompute(keep).value();
    const RecomputeReport rm = without->recompute(drop).value();
    CHECK(rm.rows_rescored > 0);
    CHECK(rm.rows_ranked < rm.scores);
    CHECK(rm.pairs_computed < rf.pairs_computed / 4);
    CHECK(without->query("SELECT count(*) FROM removed_descriptors").value().rows[0][0].text == "0");
    check_same(*with, *without);
    // A mesh removed without its descriptors kept (as before schema version 19): a full pass.
    for (Database* db : {with.get(), without.get()}) db->remove({"s7"}).value();
    testing::exec_beside(dir / ("without" + std::to_string(tile) + ".db"), "DELETE FROM removed_descriptors");
    with->recompute(keep).value();
    const RecomputeReport full = without->recompute(drop).value();
    CHECK(full.rows_rescored == 0);
    CHECK(full.rows_ranked == full.scores);
    check_same(*with, *without);
    for (Database* db : {with.get(), without.get()}) REQUIRE(db->relabel("kinds", "s2", "mug").ok());
    with->recompute(keep).value();
    const RecomputeReport relabel = without->recompute(drop).value();
    CHECK(relabel.rows_ranked < relabel.scores);  // only the moved classes' rows
    check_same(*with, *without);
  }
}

TEST_CASE("eval on a run without profiles names what it needs; a budget that fits stores them") {
  Dir dir;
  testing::write_kinds(dir.path, "s", 6, [](int i) { return std::array<double, 3>{1.0 + 0.05 * i, 1.0, 1.0}; });
  std::vector<std::string> files;
  for (int i = 0; i < 6; ++i) files.push_back(dir / ("s" + std::to_string(i) + ".off"));
  auto db = create(dir / "a.db");
  db->ingest(files, testing::small(4)).value();
  db->classify("kinds", testing::kinds_of("s", {0, 1, 2, 3, 4, 5})).value();
  RecomputeOptions drop;
  drop.profile_budget = 0;
  db->recompute(drop).value();
  EvaluationOptions eo;
  eo.ks = {1};
  const Result<EvaluationReport> r = db->evaluate(eo);
  REQUIRE_FALSE(r.ok());
  CHECK(r.status().message().find("--profile-budget") != std::string::npos);
  MESSAGE(r.status().message());
  const RecomputeReport again = db->recompute(RecomputeOptions{}).value();  // the default budget fits 6 meshes
  CHECK(again.profiles_stored);
  CHECK(profile_rows(*db) == 6 * 5 * 2);
  CHECK(db->evaluate(eo).ok());
  // Over the budget again after a change: the stored profiles go with the run's write, and a
  // budget that fits computes them again (not a fresh run over a partial table).
  REQUIRE(db->relabel("kinds", "s1", "mug").ok());
  db->recompute(drop).value();
  CHECK(profile_rows(*db) == 0);
  REQUIRE(db->relabel("kinds", "s1", "cup").ok());
  db->recompute(RecomputeOptions{}).value();
  CHECK(profile_rows(*db) == 6 * 5 * 2);
  CHECK(db->evaluate(eo).ok());
}

TEST_CASE("counted scores equal distinctions_with_ranks over the full profile, ties and all") {
  // Random descriptors with repeated meshes (equal distances), unlabelled meshes and a class
  // of one; every ranked subset and tile size.
  detail::SplitMix64 rng(11);
  const std::size_t m = 13, P = 3, dim = 8;
  std::vector<float> x(m * P * dim);
  for (float& v : x) v = float(rng.uniform());
  std::memcpy(x.data() + 5 * P * dim, x.data() + 2 * P * dim, P * dim * sizeof(float));  // mesh 5 = mesh 2
  const std::vector<int> labels{0, 1, 0, 2, -1, 0, 1, 1, 3, 0, -1, 2, 1};
  DescriptorSet set;
  set.data = x;
  set.dimension = dim;
  for (std::size_t l = 0; l <= m; ++l) set.mesh_offsets.push_back(l * P);
  ProfileOptions po;
  po.threads = 2;
  std::vector<float> prof(m * P * m);
  REQUIRE(self_distance_profiles(set, prof, po).ok());
  std::vector<std::uint32_t> row_mesh(m * P);
  for (std::size_t i = 0; i < row_mesh.size(); ++i) row_mesh[i] = std::uint32_t(i / P);
  for (Measure measure : {Measure::dcg, Measure::first_tier, Measure::e_measure}) {
    std::vector<detail::RelevantRank> want_ranks;
    std::vector<std::size_t> want_offsets;
    const std::vector<double> want =
        detail::distinctions_with_ranks(prof, m, row_mesh, labels, measure, 1, want_ranks, want_offsets).value();
    for (const std::vector<std::size_t>& ranked : {std::vector<std::size_t>{}, std::vector<std::size_t>{2, 4, 8, 12}}) {
      std::vector<std::size_t> rows = ranked;
      if (rows.empty()) {
        rows.resize(m);
        std::iota(rows.begin(), rows.end(), std::size_t(0));
      }
      for (std::size_t tile : {1u, 4u, 20u}) {
        MateKeys mates;
        std::vector<std::uint32_t> counts;
        ProfileRunner runner;
        REQUIRE(runner.counted(set, labels, rows, tile, po, mates, counts, {}).ok());
        // The class-mate pass split in shares: their keys summed are the whole pass's.
        for (int shares : {2, 3}) {
          std::vector<std::uint64_t> sum(mates.keys.size(), 0);
          std::size_t nonzero_shares = 0;
          for (int share = 0; share < shares; ++share) {
            MateKeys part;
            REQUIRE(mate_keys(set, labels, rows, po, part, share, shares).ok());
            REQUIRE(part.offsets == mates.offsets);
            bool any = false;
            for (std::size_t i = 0; i < sum.size(); ++i) {
              CHECK((sum[i] == 0 || part.keys[i] == 0));  // each class in one share
              sum[i] += part.keys[i];
              any = any || part.keys[i] != 0;
            }
            nonzero_shares += any;
          }
          CHECK(sum == mates.keys);
          CHECK(nonzero_shares >= 2);  // two classes or more have ranked rows: the work is split
        }
        const CountedScores got = counted_scores(labels, mates, counts, measure).value();
        for (std::size_t k = 0; k < rows.size(); ++k)
          for (std::size_t p = 0; p < P; ++p) {
            const std::size_t r = k * P + p, w = rows[k] * P + p;
            CAPTURE(r);
            if (std::isnan(want[w])) CHECK(std::isnan(got.scores[r]));
            else CHECK(std::memcmp(&want[w], &got.scores[r], sizeof(double)) == 0);
            REQUIRE(mates.offsets[r + 1] - mates.offsets[r] == want_offsets[w + 1] - want_offsets[w]);
            for (std::size_t j = 0; j < mates.offsets[r + 1] - mates.offsets[r]; ++j) {
              CHECK(got.mate_key[mates.offsets[r] + j] == want_ranks[want_offsets[w] + j].key);
              CHECK(got.mate_rank[mates.offsets[r] + j] == want_ranks[want_offsets[w] + j].rank);
            }
          }
      }
    }
  }
}
