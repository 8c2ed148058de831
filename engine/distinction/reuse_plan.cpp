// The incremental recompute's reuse planner: see reuse_plan.h (paper Sec. 3.3).
#include "distinction/reuse_plan.h"

#include <algorithm>
#include <map>
#include <unordered_map>

namespace distinct::detail {

bool parse_fingerprint(const std::string& fingerprint, std::vector<std::int64_t>& ids, std::vector<std::string>& hashes) {
  for (std::size_t at = 0; at < fingerprint.size();) {
    std::size_t end = fingerprint.find(',', at);
    if (end == std::string::npos) end = fingerprint.size();
    const std::string entry = fingerprint.substr(at, end - at);
    const std::size_t colon = entry.find(':');
    if (colon == 0 || colon == std::string::npos || entry.find_first_not_of("0123456789") != colon || colon > 18) return false;
    ids.push_back(std::stoll(entry.substr(0, colon)));
    hashes.push_back(entry.substr(colon + 1));
    at = end + 1;
  }
  return true;
}

std::optional<std::vector<std::size_t>> plan_relabel(std::span<const std::int64_t> was, std::span<const std::int64_t> now) {
  if (was.size() != now.size()) return std::nullopt;
  const std::size_t m = now.size();
  std::vector<std::int64_t> moved;  // the classes a mesh left or joined
  for (std::size_t l = 0; l < m; ++l)
    if (was[l] != now[l]) {
      if (was[l] < 0 || now[l] < 0) return std::nullopt;
      moved.insert(moved.end(), {was[l], now[l]});
    }
  std::vector<std::size_t> rows;
  for (std::size_t l = 0; l < m; ++l)
    if (std::find(moved.begin(), moved.end(), now[l]) != moved.end()) rows.push_back(l);
  return rows;
}

std::optional<JoinLeavePlan> plan_join_leave(const RunMembers& run, const RunMembers& now,
                                             std::span<const RemovedMesh> removed) {
  const std::vector<std::int64_t>&was = run.labels, &labels = now.labels;
  if (was.size() != run.ids.size() || run.hashes.size() != run.ids.size()) return std::nullopt;
  const std::size_t m = now.ids.size();
  std::unordered_map<std::int64_t, std::size_t> old_at, now_at;
  for (std::size_t i = 0; i < run.ids.size(); ++i) old_at[run.ids[i]] = i;
  for (std::size_t l = 0; l < m; ++l) now_at[now.ids[l]] = l;
  JoinLeavePlan plan;
  plan.added.assign(m, 0);
  plan.old_label.assign(m, -1);
  std::map<std::int64_t, std::int64_t> to_new, to_old;
  for (std::size_t l = 0; l < m; ++l) {
    const auto it = old_at.find(now.ids[l]);
    if (it == old_at.end()) {
      plan.added[l] = 1;
      plan.joined.push_back(l);
      continue;
    }
    const std::int64_t a = was[it->second], b = labels[l];
    if (run.hashes[it->second] != now.hashes[l] || (a < 0) != (b < 0)) return std::nullopt;  // changed: its pairs, or two lists
    if (a < 0) continue;
    if (to_new.emplace(a, b).first->second != b || to_old.emplace(b, a).first->second != a) return std::nullopt;  // moved
    plan.old_label[l] = a;
  }
  for (std::size_t l : plan.joined)
    if (labels[l] >= 0) plan.gained.insert(labels[l]);
  if (plan.joined.size() + 1 >= m) return std::nullopt;  // (mostly new: from scratch)
  // Removed meshes that were ranked (labelled): their distances to every region are the pairs
  // kept for them.
  for (std::size_t i = 0; i < run.ids.size(); ++i) {
    if (now_at.count(run.ids[i]) || was[i] < 0) continue;
    const auto r = std::find_if(removed.begin(), removed.end(), [&](const RemovedMesh& x) { return x.id == run.ids[i]; });
    if (r == removed.end() || r->hash != run.hashes[i]) return std::nullopt;
    plan.gone.push_back({run.ids[i], run.hashes[i]});
  }
  return plan;
}

void plan_rescore(JoinLeavePlan& plan, const RunMembers& run, const RunMembers& now, std::size_t points,
                  const std::function<std::size_t(std::int64_t id)>& stored_entries) {
  const std::size_t m = now.ids.size();
  std::map<std::int64_t, std::vector<std::int64_t>> members;  // class -> the run's labelled members, by id
  for (std::size_t i = 0; i < run.ids.size(); ++i)
    if (run.labels[i] >= 0) members[run.labels[i]].push_back(run.ids[i]);
  plan.full.assign(m, 0);
  plan.rescored.assign(m, 0);
  plan.mate_ids.assign(m, {});
  for (std::size_t l = 0; l < m; ++l) {
    if (now.labels[l] < 0) continue;
    if (plan.added[l] || plan.gained.count(now.labels[l])) {
      plan.full[l] = 1;
      continue;
    }
    for (std::int64_t id : members[plan.old_label[l]])
      if (id != now.ids[l]) plan.mate_ids[l].push_back(id);
    const bool valid = stored_entries(now.ids[l]) == points * plan.mate_ids[l].size();
    (valid ? plan.rescored : plan.full)[l] = 1;
  }
}

}  // namespace distinct::detail
