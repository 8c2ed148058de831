// Recompute, writing the run (see recompute.h): only the scores that changed, in one
// transaction, and the vertex maps of the meshes with a changed score (paper Sec. 3.4).
#include "store/recompute.h"

namespace distinct::detail {

Status Recompute::write_run(std::vector<std::vector<double>>& scores) {
  // Over the profile budget the run keeps no profiles: those stored before go with this write.
  std::vector<std::size_t> drop;
  if (free_)
    for (std::size_t si : scale_idx_)
      if (detail::profiles_exist(db_, ps_.id, si)) drop.push_back(si);
  if (!drop.empty() && check_) detail::fail_if_damaged(db_.path(), check_({"profiles"}));
  detail::Transaction tx(db_);
  for (std::size_t si : drop) detail::drop_scale_profiles(db_, ps_.id, si);
  const std::optional<detail::StoredRun> stored = detail::find_run(db_, key_);
  const double old_sigma = stored ? stored->inputs.sigma : o_.sigma;
  const std::int64_t run = detail::upsert_run(db_, key_, inputs_, stored ? std::optional(stored->id) : std::nullopt);
  // Scales not computed now leave the run: the run's inputs no longer describe them.
  if (stored) detail::drop_run_scales(db_, run, scale_idx_, o_.store_vertex_maps);
  const std::vector<std::vector<double>> old =
      old_.empty() ? detail::read_run_scores(db_, run, ps_.scales.size(), scale_idx_, regions_, meshes_, leftovers_)
                   : std::move(old_);
  if (leftovers_.run == run) detail::drop_run_leftovers(db_, leftovers_);
  std::vector<char> changed(meshes_.size(), old_sigma != o_.sigma);  // meshes whose vertex maps are out of date
  // The changed scores are written in the table's key order (region, then scale): each
  // write lands beside the last (in scale order, 1.6x as long on SHREC07's 136k).
  struct Put {
    std::int64_t region;
    std::uint32_t scale;
    bool existed;
    double value;
  };
  std::vector<Put> puts;
  for (std::size_t scale : scale_idx_) {
    if (!o_.approximate) scores[scale] = std::move(exact_[scale]);  // ranked with the profiles
    for (std::size_t i = 0; i < scores[scale].size(); ++i) {
      const double now = scores[scale][i], before = old[scale][i];
      ++report_.scores;
      if (std::isnan(now)) ++report_.unrankable;
      if (std::isnan(now) ? std::isnan(before) : now == before) continue;
      changed[i / ps_.points] = 1;
      puts.push_back({regions_.ids[i], std::uint32_t(scale), before != detail::kAbsent, now});
    }
  }
  std::sort(puts.begin(), puts.end(), [](const Put& a, const Put& b) { return std::tie(a.region, a.scale) < std::tie(b.region, b.scale); });
  detail::ScoreWriter writer(db_, run);
  for (std::size_t k = 0; k < puts.size(); ++k) {
    writer.put(puts[k].region, puts[k].scale, puts[k].value, puts[k].existed);
    if (o_.progress && (k + 1) % 65536 == 0) o_.progress({"scores", k + 1, puts.size()});
  }
  report_.scores_written += puts.size();
  if (o_.progress) o_.progress({"scores", puts.size(), puts.size()});
  if (!o_.approximate) {
    // The class-mate ranks of the regions ranked or re-scored now (all of them replace the
    // run's when every region was ranked); the pairs to removed meshes are no longer needed.
    // Only a run of every scale keeps them (a mesh's row holds all scales, ascending).
    std::vector<char> computed(ps_.scales.size(), 0);
    for (std::size_t scale : scale_idx_) computed[scale] = 1;
    const bool every = std::find(computed.begin(), computed.end(), 0) == computed.end();
    if (ranks_complete_ || !every) detail::delete_run_ranks(db_, run);
    for (std::size_t l = 0; every && l < meshes_.size(); ++l) {
      std::vector<const std::vector<detail::RelevantRank>*> per;
      bool keys = false;
      for (std::size_t scale = 0; scale < ps_.scales.size(); ++scale) {
        const ScaleRanks& r = ranks_[scale];
        if (r.have.empty() || !r.have[l]) continue;
        per.push_back(&r.mates[l]);
        keys = keys || r.keys[l];
      }
      // Every path ranks or re-scores a mesh at all scales or at none.
      if (!per.empty() && per.size() != ps_.scales.size()) fail(ErrorCode::internal, "class-mate ranks of some scales only");
      if (!per.empty()) detail::write_run_ranks(db_, run, meshes_.meshes[l].id, per, keys);
    }
    for (const auto& [id, hash] : detail::removed_meshes(db_)) detail::forget_removed_mesh(db_, id, hash);
  }
  if (o_.store_vertex_maps) {
    const auto t_maps = Clock::now();
    if (Status s = write_vertex_maps(run, scores, changed); !s.ok()) return s;
    report_.vertex_map_seconds = seconds_since(t_maps);
  }
  tx.commit();
  return {};
}

Status Recompute::write_vertex_maps(std::int64_t run, const std::vector<std::vector<double>>& scores, std::vector<char>& changed) {
  const std::vector<std::size_t> have = detail::vertex_map_counts(db_, run, meshes_);
  std::vector<std::size_t> todo;
  for (std::size_t l = 0; l < meshes_.size(); ++l)
    if (changed[l] || have[l] != scale_idx_.size()) todo.push_back(l);
  std::vector<Mesh> geometry(todo.size());
  for (std::size_t k = 0; k < todo.size(); ++k) geometry[k] = detail::read_geometry(db_, meshes_.meshes[todo[k]].id, false);
  std::vector<std::vector<std::vector<float>>> maps(todo.size());  // -> scale -> vertex values
  const std::size_t points = ps_.points;
  detail::parallel_for(todo.size(), o_.threads, 1, [&](std::size_t k, std::size_t, unsigned) {
    const std::size_t l = todo[k];
    std::vector<std::span<const double>> layers(scale_idx_.size());
    for (std::size_t si = 0; si < scale_idx_.size(); ++si)
      layers[si] = std::span<const double>(scores[scale_idx_[si]]).subspan(l * points, points);
    Result<std::vector<std::vector<float>>> m = vertex_maps(geometry[k], std::span<const Vec3>(regions_.centres).subspan(l * points, points),
                                                            layers, o_.sigma * meshes_.meshes[l].radius_max);
    if (!m.ok()) fail(m.status().code(), m.status().message());
    maps[k] = std::move(*m);
  });
  for (std::size_t k = 0; k < todo.size(); ++k)
    for (std::size_t si = 0; si < scale_idx_.size(); ++si) {
      detail::write_vertex_map(db_, run, meshes_.meshes[todo[k]].id, scale_idx_[si], maps[k][si]);
      ++report_.vertex_maps_written;
    }
  return {};
}

}  // namespace distinct::detail
