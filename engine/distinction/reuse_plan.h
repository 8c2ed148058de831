// The incremental recompute's reuse planner (paper Sec. 3.3: a region's distinction depends
// only on where its own class lies in its ranked list of every other labelled mesh): from a
// stored run's meshes and labels and the current ones, what an add, a remove or a relabel
// keeps, re-ranks from profile rows and re-scores from stored class-mate ranks. Pure code
// over arrays; store/recompute_reuse.cpp reads the inputs and carries the plan out.
// Internal. tests/unit/reuse_plan_test.cpp checks it without a database; recompute_test
// ("an added or removed mesh ...") plans each step from the store's own tables and checks the
// store ranks and re-scores exactly the meshes the plan names.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

namespace distinct::detail {

// A run's ranked meshes (or the current ones), in ranking order: id, content hash and class
// (any id; -1 unlabelled).
struct RunMembers {
  std::vector<std::int64_t> ids;
  std::vector<std::string> hashes;
  std::vector<std::int64_t> labels;
};

// A run's meshes fingerprint ('id:hash,...') read back into ids and hashes; false when
// malformed.
bool parse_fingerprint(const std::string& fingerprint, std::vector<std::int64_t>& ids, std::vector<std::string>& hashes);

// A relabel (the same meshes, every mesh labelled before and after): the meshes whose scores
// can change, those now in a class some mesh left or joined. Nothing when a mesh gained or
// lost its label (the ranked lists change: every region is ranked).
std::optional<std::vector<std::size_t>> plan_relabel(std::span<const std::int64_t> was, std::span<const std::int64_t> now);

// A mesh removed since the run (table removed_meshes): id and the content hash it had.
struct RemovedMesh {
  std::int64_t id = 0;
  std::string hash;
};

// Meshes added or removed, every kept mesh's content and class unchanged (the same partition
// of the kept meshes, whatever the class ids).
struct JoinLeavePlan {
  std::vector<char> added;              // per current mesh: new to the run
  std::vector<std::size_t> joined;      // the added meshes, ascending
  std::vector<std::int64_t> old_label;  // per current mesh: its class in the run (-1: none, or added)
  std::set<std::int64_t> gained;        // current classes with an added member
  std::vector<RemovedMesh> gone;        // the run's labelled meshes removed since, in run order
  // Per current mesh: ranked from its profile rows (new, or of a class that gained a member,
  // or without valid stored ranks) or re-scored from its stored class-mate ranks; set by
  // plan_rescore. mate_ids[l]: a re-scored mesh's class-mates in the run, by id.
  std::vector<char> full, rescored;
  std::vector<std::vector<std::int64_t>> mate_ids;
};

// The add/remove plan, or nothing when it does not apply: a kept mesh changed content or
// class, the run has no such mesh list, a removed labelled mesh is not in `removed` with the
// hash it had, or nearly every mesh is new (from scratch is as cheap).
std::optional<JoinLeavePlan> plan_join_leave(const RunMembers& run, const RunMembers& now,
                                             std::span<const RemovedMesh> removed);

// Completes `plan`: which meshes are re-scored and their class-mates. `stored_entries(id)`:
// how many class-mate ranks the run keeps for mesh `id` (SIZE_MAX: none); valid when it is
// points x its class-mates in the run.
void plan_rescore(JoinLeavePlan& plan, const RunMembers& run, const RunMembers& now, std::size_t points,
                  const std::function<std::size_t(std::int64_t id)>& stored_entries);

}  // namespace distinct::detail
