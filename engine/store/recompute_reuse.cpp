// Recompute, the incremental paths (see recompute.h): after a relabel only the meshes of the
// classes that changed are re-ranked; after an add or remove a region is re-scored from its
// stored class-mate ranks and its distances to the meshes that joined or left its list.
#include "store/recompute.h"

namespace distinct::detail {

bool Recompute::rerank_relabelled() {
  if (profiles_lost_) return false;
  if (!o_.scales.empty()) return false;
  const std::optional<detail::StoredRun> run = detail::find_run(db_, key_);
  if (!run || run->inputs.fingerprint != inputs_.fingerprint || run->inputs.sigma != inputs_.sigma) return false;
  const std::vector<std::int64_t>&was = run->inputs.labels, &now = inputs_.labels;
  const std::size_t m = meshes_.size(), points = ps_.points, scales = ps_.scales.size();
  if (was.size() != m || detail::run_score_count(db_, run->id) != m * points * scales) return false;
  const std::optional<std::vector<std::size_t>> plan = plan_relabel(was, now);
  if (!plan) return false;  // the ranked meshes change: every list
  const std::vector<std::size_t>& rows = *plan;  // the meshes whose scores can change
  old_ = detail::read_run_scores(db_, run->id, scales, scale_idx_, regions(), meshes_, leftovers_);
  for (const std::vector<double>& o : old_)
    if (std::find(o.begin(), o.end(), detail::kAbsent) != o.end()) return false;
  std::vector<std::vector<double>> ranked(scales);
  for (std::size_t scale : scale_idx_) {
    ranked[scale] = old_[scale];
    if (!rank_rows(scale, rows, ranked[scale])) return false;
  }
  for (std::size_t scale : scale_idx_) exact_[scale] = std::move(ranked[scale]);
  report_.rows_ranked = rows.size() * points * scale_idx_.size();
  return true;
}

bool Recompute::removed_columns(std::size_t scale, const std::vector<RemovedMesh>& gone, const std::vector<std::size_t>& which,
                                std::vector<std::vector<float>>& cols) {
  std::vector<std::vector<float>> kept(which.size());
  for (std::size_t i = 0; i < which.size(); ++i)
    if (!detail::read_removed_descriptors(db_, ps_, scale, gone[which[i]].id, kept[i])) return false;
  const DescriptorSet set = load_descriptors(scale);
  const auto t_run = Clock::now();
  const ProfileOptions po = kernel_options();
  for (std::size_t i = 0; i < which.size(); ++i) {
    DescriptorSet one;  // the removed mesh, its points as one mesh
    one.data = kept[i];
    one.dimension = ps_.dimension;
    one.mesh_offsets = {0, ps_.points};
    std::vector<float>& col = cols[which[i]];
    col.assign(set.rows(), 0.0f);  // every region to the removed mesh: a column of the profile matrix
    if (Status s = distance_profiles(set, one, col, po); !s.ok()) fail(s.code(), s.message());
    report_.pairs_computed += meshes_.size();
  }
  report_.kernel_seconds += seconds_since(t_run);
  return true;
}

bool Recompute::rank_joined_left() {
  if (profiles_lost_) return false;
  if (!o_.scales.empty()) return false;
  const std::optional<detail::StoredRun> run = detail::find_run(db_, key_);
  if (!run || run->inputs.fingerprint == inputs_.fingerprint || run->inputs.sigma != inputs_.sigma) return false;
  // The run's meshes ('id:hash,...', by id) and labels, and the current ones: the plan.
  RunMembers was_run, now_run;
  if (!parse_fingerprint(run->inputs.fingerprint, was_run.ids, was_run.hashes)) return false;
  was_run.labels = run->inputs.labels;
  for (const RankedMesh& mesh : meshes_.meshes) {
    now_run.ids.push_back(mesh.id);
    now_run.hashes.push_back(mesh.hash);
  }
  now_run.labels = inputs_.labels;
  std::vector<RemovedMesh> removed;
  for (const auto& [id, hash] : detail::removed_meshes(db_)) removed.push_back({id, hash});
  std::optional<JoinLeavePlan> planned = plan_join_leave(was_run, now_run, removed);
  if (!planned) return false;
  JoinLeavePlan& plan = *planned;
  const std::vector<std::int64_t>& now = inputs_.labels;
  const std::size_t m = meshes_.size(), points = ps_.points, scales = ps_.scales.size();
  const std::vector<char>& added = plan.added;
  const std::vector<std::size_t>& joined = plan.joined;
  const std::vector<RemovedMesh>& gone = plan.gone;
  old_ = detail::read_run_scores(db_, run->id, scales, scale_idx_, regions(), meshes_, leftovers_);
  for (std::size_t l = 0; l < m; ++l)
    if (!added[l])
      for (std::size_t s = 0; s < scales; ++s)
        for (std::size_t p = 0; p < points; ++p)
          if (old_[s][l * points + p] == detail::kAbsent) return false;
  // Each kept labelled mesh's class-mates in the run and their stored ranks; a mesh of a class
  // that gained a member, or without valid stored ranks, is ranked from its rows.
  const detail::RunRanks stored = detail::read_run_ranks(db_, run->id, scales);
  plan_rescore(plan, was_run, now_run, points, [&](std::int64_t id) {
    const auto it = stored.find(id);
    return it == stored.end() ? SIZE_MAX : it->second.each;
  });
  const std::vector<char>&full = plan.full, &rescored = plan.rescored;
  const std::vector<std::vector<std::int64_t>>& mate_ids = plan.mate_ids;
  // The removed meshes' columns, for the regions re-scored: read before anything is computed,
  // from the stored profiles, or else computed from the removed mesh's kept descriptors (a
  // recompute without profiles); a column that is neither means every region is ranked instead.
  std::vector<std::vector<std::vector<float>>> gone_cols(scales, std::vector<std::vector<float>>(gone.size()));
  for (std::size_t scale : scale_idx_) {
    std::vector<std::size_t> missing;  // positions in `gone`
    const auto t_cols = Clock::now();
    for (std::size_t g = 0; g < gone.size(); ++g)
      if (free_ || !detail::read_profile_column(db_, ps_, scale, meshes_, gone[g].id, gone[g].hash, rescored, gone_cols[scale][g]))
        missing.push_back(g);
    report_.profile_read_seconds += seconds_since(t_cols);
    if (!missing.empty() && !removed_columns(scale, gone, missing, gone_cols[scale])) return false;
  }
  // From here on this path is taken (a false below leaves only valid stored pairs behind).
  ranks_.assign(scales, {});
  std::vector<std::size_t> rows;  // meshes ranked from their rows
  for (std::size_t l = 0; l < m; ++l)
    if (full[l]) rows.push_back(l);
  std::size_t labelled = 0;
  for (std::int64_t c : now) labelled += c >= 0;
  std::vector<float> joined_cols;  // joined_cols[(y * points + p) * |joined| + k]: mesh y's point p to joined[k]
  for (std::size_t scale : scale_idx_) {
    if (!joined.empty()) {
      joined_cols.assign(m * points * joined.size(), 0.0f);
      std::size_t first = 0;  // position of the chunk's first member in `joined`
      Status st = compute_profiles(scale, joined, added, matrix_,
                                   [&](const std::vector<std::size_t>& mem, std::span<const float>, std::span<const float> back) {
        // Before the chunk's pairs are stored (the check ran beside the reads and the kernel).
        await_check();
        if (!free_ && check_ && !profiles_checked_) detail::fail_if_damaged(db_.path(), check_({"profiles"}));
        profiles_checked_ = true;
        for (std::size_t y = 0; y < m; ++y)
          if (!added[y])
            for (std::size_t p = 0; p < points; ++p)
              for (std::size_t k = 0; k < mem.size(); ++k)
                joined_cols[(y * points + p) * joined.size() + first + k] = back[(y * points + p) * mem.size() + k];
        first += mem.size();
      });
      if (!st.ok()) fail(st.code(), st.message());
    }
    std::vector<double> scores(m * points, std::numeric_limits<double>::quiet_NaN());
    if (!rank_rows(scale, rows, scores)) return false;
    const auto t_rank = Clock::now();
    // The others: their stored class-mates, less the removed meshes, past the joined ones.
    ScaleRanks& kept = ranks_[scale];
    std::vector<std::size_t> todo;
    for (std::size_t l = 0; l < m; ++l)
      if (rescored[l]) todo.push_back(l);
    detail::parallel_for(todo.size(), o_.threads, 4, [&](std::size_t begin, std::size_t end, unsigned) {
      std::vector<detail::ListChange> leaving(gone.size()), joining;
      std::vector<detail::RelevantRank> mates_p;
      std::vector<std::int64_t> ids_p;
      for (std::size_t t = begin; t < end; ++t) {
        const std::size_t l = todo[t], c = mate_ids[l].size();
        const detail::StoredRanks& was_ranks = stored.at(meshes_.meshes[l].id);
        std::vector<detail::RelevantRank> out;
        out.reserve(points * c);
        for (std::size_t p = 0; p < points; ++p) {
          for (std::size_t g = 0; g < gone.size(); ++g)
            leaving[g] = {gone[g].id, detail::distance_key(gone_cols[scale][g][l * points + p])};
          joining.clear();
          for (std::size_t k = 0; k < joined.size(); ++k)
            if (now[joined[k]] >= 0)
              joining.push_back({meshes_.meshes[joined[k]].id, detail::distance_key(joined_cols[(l * points + p) * joined.size() + k])});
          was_ranks.entries(scale, p * c, c, mates_p);
          ids_p = mate_ids[l];
          scores[l * points + p] = detail::rescore(mates_p, ids_p, leaving, joining, labelled - 1, o_.measure);
          out.insert(out.end(), mates_p.begin(), mates_p.end());
        }
        kept.keys[l] = ids_p.size() != mate_ids[l].size();  // a class-mate left
        kept.mates[l] = std::move(out);
        kept.have[l] = 1;
      }
    });
    exact_[scale] = std::move(scores);
    early_score_seconds_ += seconds_since(t_rank);
    report_.rows_ranked += rows.size() * points;
    report_.rows_rescored += todo.size() * points;
  }
  return true;
}

}  // namespace distinct::detail
