// The reuse planner (distinction/reuse_plan.h) without a database: what an add, a remove and a
// relabel keep, re-rank and re-score. The steps are those of recompute_test's "an added or
// removed mesh re-scores ..." case, where the store reports the same counts (rows_ranked =
// full meshes x points x scales, rows_rescored = re-scored meshes x points x scales).
#include <doctest/doctest.h>

#include <algorithm>
#include <map>
#include <numeric>

#include "distinction/reuse_plan.h"

using namespace distinct::detail;

namespace {

// Meshes s0..s9 (ids 1..10), kinds by i % 3: 0 mug, 1 cup, 2 torus; `present` labelled.
RunMembers members(const std::vector<int>& meshes, const std::vector<int>& labelled) {
  RunMembers r;
  for (int i : meshes) {
    r.ids.push_back(i + 1);
    r.hashes.push_back("h" + std::to_string(i));
    r.labels.push_back(std::find(labelled.begin(), labelled.end(), i) != labelled.end() ? i % 3 : -1);
  }
  return r;
}

std::size_t count(const std::vector<char>& v) { return std::size_t(std::count(v.begin(), v.end(), 1)); }

// Every kept mesh has valid stored ranks: its points x class-mates in `run`.
JoinLeavePlan plan(const RunMembers& run, const RunMembers& now, const std::vector<RemovedMesh>& removed, std::size_t points) {
  std::optional<JoinLeavePlan> p = plan_join_leave(run, now, removed);
  REQUIRE(p);
  std::map<std::int64_t, std::size_t> mates;
  for (std::size_t i = 0; i < run.ids.size(); ++i)
    if (run.labels[i] >= 0) mates[run.ids[i]] = std::size_t(std::count(run.labels.begin(), run.labels.end(), run.labels[i])) - 1;
  plan_rescore(*p, run, now, points, [&](std::int64_t id) { return mates.count(id) ? points * mates[id] : SIZE_MAX; });
  return *p;
}

}  // namespace

TEST_CASE("reuse plan: a cup joins, so the cups are ranked from their rows and every other mesh re-scored") {
  const RunMembers run = members({0, 1, 2, 3, 4, 5, 6}, {0, 1, 2, 3, 4, 5, 6});
  const RunMembers now = members({0, 1, 2, 3, 4, 5, 6, 7}, {0, 1, 2, 3, 4, 5, 6, 7});
  const JoinLeavePlan p = plan(run, now, {}, 6);
  CHECK(p.joined == std::vector<std::size_t>{7});
  CHECK(p.gained == std::set<std::int64_t>{1});
  CHECK(count(p.full) == 3);      // s1 s4 s7: the store's rows_ranked 3 x 6 x 2
  CHECK(count(p.rescored) == 5);  // rows_rescored 5 x 6 x 2
  CHECK(p.mate_ids[0] == std::vector<std::int64_t>{4, 7});  // s0's fellow mugs s3, s6
}

TEST_CASE("reuse plan: a mug and a torus leave, so nothing is ranked and the six others are re-scored") {
  const RunMembers run = members({0, 1, 2, 3, 4, 5, 6, 7}, {0, 1, 2, 3, 4, 5, 6, 7});
  const RunMembers now = members({0, 1, 2, 4, 6, 7}, {0, 1, 2, 4, 6, 7});
  const std::vector<RemovedMesh> removed{{4, "h3"}, {6, "h5"}};
  const JoinLeavePlan p = plan(run, now, removed, 6);
  CHECK(p.gone.size() == 2);
  CHECK(count(p.full) == 0);
  CHECK(count(p.rescored) == 6);
  CHECK(p.mate_ids[0] == std::vector<std::int64_t>{4, 7});  // still the run's mates: s3 leaves the list when re-scored
  // The removed mesh must be in removed_meshes with the content it had, else nothing applies.
  CHECK_FALSE(plan_join_leave(run, now, std::vector<RemovedMesh>{{4, "h3"}}));
  CHECK_FALSE(plan_join_leave(run, now, std::vector<RemovedMesh>{{4, "h3"}, {6, "other"}}));
}

TEST_CASE("reuse plan: one leaves and two join in one step; an unlabelled mesh joins no list") {
  const RunMembers run = members({0, 1, 2, 4, 6, 7}, {0, 1, 2, 4, 6, 7});
  const RunMembers now = members({1, 2, 4, 6, 7, 8, 9}, {1, 2, 4, 6, 7, 8});
  const JoinLeavePlan p = plan(run, now, {{1, "h0"}}, 6);
  CHECK(count(p.full) == 2);      // the tori s2, s8
  CHECK(count(p.rescored) == 4);  // s1 s4 s6 s7
  CHECK(p.full[6] == 0);          // s9, unclassified: neither
  CHECK(p.rescored[6] == 0);
}

TEST_CASE("reuse plan: stored ranks that do not fit the run's classes send the mesh to be ranked") {
  const RunMembers run = members({1, 2, 4, 6, 7, 8, 9}, {1, 2, 4, 6, 7, 8});
  const RunMembers now = members({1, 2, 4, 6, 8, 9}, {1, 2, 4, 6, 8});
  std::optional<JoinLeavePlan> p = plan_join_leave(run, now, std::vector<RemovedMesh>{{8, "h7"}});
  REQUIRE(p);
  // s1 (id 2) keeps one entry too few; the rest fit.
  plan_rescore(*p, run, now, 6, [&](std::int64_t id) -> std::size_t {
    std::size_t mates = 0;
    for (std::size_t i = 0; i < run.ids.size(); ++i)
      if (run.ids[i] == id) mates = std::size_t(std::count(run.labels.begin(), run.labels.end(), run.labels[i])) - 1;
    return id == 2 ? 6 * mates - 1 : 6 * mates;
  });
  CHECK(p->full[0] == 1);
  CHECK(count(p->full) == 1);
  CHECK(count(p->rescored) == 4);
}

TEST_CASE("reuse plan: a kept mesh that changed content or class, or mostly new meshes, is no add/remove step") {
  const RunMembers run = members({0, 1, 2, 3, 4}, {0, 1, 2, 3, 4});
  RunMembers now = members({0, 1, 2, 3, 4, 5}, {0, 1, 2, 3, 4, 5});
  now.hashes[2] = "edited";
  CHECK_FALSE(plan_join_leave(run, now, {}));
  now = members({0, 1, 2, 3, 4, 5}, {0, 1, 2, 3, 4, 5});
  now.labels[1] = 2;  // s1 moves from the cups to the tori
  CHECK_FALSE(plan_join_leave(run, now, {}));
  now = members({0, 1, 2, 3, 4}, {0, 1, 2, 3, 4});
  for (auto& c : now.labels) c += 10;  // classes renumbered, the same partition: still applies
  CHECK(plan_join_leave(run, now, {}));
  CHECK_FALSE(plan_join_leave(members({0}, {0}), members({0, 1, 2}, {0, 1, 2}), {}));  // mostly new
}

TEST_CASE("reuse plan: a relabel re-ranks the meshes of the classes a mesh left or joined") {
  const std::vector<std::int64_t> was{0, 1, 2, 0, 1, 2}, now{0, 1, 2, 0, 2, 2};  // the 5th mesh: 1 -> 2
  const std::optional<std::vector<std::size_t>> rows = plan_relabel(was, now);
  REQUIRE(rows);
  CHECK(*rows == std::vector<std::size_t>{1, 2, 4, 5});
  CHECK(plan_relabel(was, was)->empty());
  CHECK_FALSE(plan_relabel(was, std::vector<std::int64_t>{0, 1, 2, 0, -1, 2}));  // lost its label
}

TEST_CASE("reuse plan: a run's fingerprint reads back, a malformed one is refused") {
  std::vector<std::int64_t> ids;
  std::vector<std::string> hashes;
  CHECK(parse_fingerprint("1:ab,20:cd", ids, hashes));
  CHECK(ids == std::vector<std::int64_t>{1, 20});
  CHECK(hashes == std::vector<std::string>{"ab", "cd"});
  for (const char* bad : {":ab", "x1:ab", "1ab", "1234567890123456789:a"}) {
    ids.clear();
    hashes.clear();
    CHECK_FALSE(parse_fingerprint(bad, ids, hashes));
  }
}
