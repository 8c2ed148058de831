// Recompute, approximate distinction (docs/approximate.md; see recompute.h): each scale's
// FLANN index (Muja & Lowe 2014) kept up to date (store/ann_store.cpp), its neighbour lists
// searched or merged, and scored by neighbor_distinctions() (distinction/measures.cpp).
#include "store/recompute.h"

namespace distinct::detail {

void Recompute::open_scale_index(std::size_t si, ScaleIndex& out) {
  const std::size_t scale = scale_idx_[si];
  const auto t_ann = Clock::now();
  detail::read_scale_descriptors(db_, ps_, scale, regions(), out.x);
  detail::Transaction itx(db_);
  out.sync = detail::sync_ann_index(db_, ps_.id, scale, o_.ann, out.x, ps_.dimension, regions_.ids, true);
  itx.commit();
  if (out.sync.built)  // deferred: built here, beside the search of the scale before
    out.building = std::async(std::launch::async, [this, &out] { detail::build_ann_index(out.sync, out.x, ps_.dimension, o_.ann); });
  report_.ann_index_seconds += seconds_since(t_ann);
}

Status Recompute::approximate_scores(std::vector<std::vector<double>>& scores) {
  std::vector<ScaleIndex> idx(scale_idx_.size());
  if (!idx.empty()) open_scale_index(0, idx[0]);
  for (std::size_t si = 0; si < scale_idx_.size(); ++si) {
    ScaleIndex& cur = idx[si];
    const auto t_ann = Clock::now();
    if (cur.building.valid()) {
      cur.building.get();  // rethrows a failed build
      detail::Transaction itx(db_);
      detail::store_ann_index(db_, ps_.id, scale_idx_[si], o_.ann, ps_.dimension, cur.sync);
      itx.commit();
    }
    report_.ann_index_seconds += seconds_since(t_ann);
    // Wait for nothing else: the next scale's index builds beside this search.
    if (si + 1 < idx.size()) open_scale_index(si + 1, idx[si + 1]);
    // On an error (or a throw) the next scale's build is waited for by its future's destructor
    // (std::async's), before its buffers go.
    if (Status s = search_scale(si, cur, scores[scale_idx_[si]]); !s.ok()) return s;
    cur = ScaleIndex{};  // frees the descriptors and the index
  }
  return {};
}

Status Recompute::search_scale(std::size_t si, const ScaleIndex& in, std::vector<double>& out) {
  const std::size_t scale = scale_idx_[si];
  const detail::AnnSync& sync = in.sync;
  const AnnIndex& index = sync.index;
  report_.ann_built += sync.built;
  report_.ann_added += sync.built ? 0 : sync.added;
  report_.ann_removed += sync.removed;
  if (sync.built) report_.ann_build_reasons.push_back(sync.why_built);
  const std::string where = " scale " + std::to_string(ps_.scales[scale]);
  if (o_.progress) o_.progress({"index" + where, si + 1, scale_idx_.size()});
  // Index point -> ranked mesh (UINT32_MAX: removed, or a region of no ranked mesh).
  std::vector<std::uint32_t> point_mesh(sync.slots.size(), std::uint32_t(-1));
  for (std::size_t k = 0; k < sync.slots.size(); ++k) {
    auto it = sync.slots[k] == 0 ? regions_.row_of.end() : regions_.row_of.find(sync.slots[k]);
    if (it != regions_.row_of.end()) point_mesh[k] = std::uint32_t(it->second / ps_.points);
  }
  const std::size_t m = meshes_.size(), points = ps_.points, k = o_.neighbors, d = ps_.dimension;
  const std::size_t now = index.points();
  const auto t_knn = Clock::now();
  // The stored lists; those of an earlier index build are gone with it.
  if (sync.built) detail::drop_neighbor_lists_of_other_builds(db_, ps_.id, scale, sync.sha256);
  const std::string search = "checks=" + std::to_string(checks()) + " neighbors=" + std::to_string(k);
  std::vector<std::size_t> ids;
  const std::vector<detail::NeighborListStamp> stamp =
      detail::read_neighbor_lists(db_, ps_.id, scale, search, meshes_, points, k, ids);
  // Per mesh: searched (all its rows), or valid, and then per row searched or merged.
  std::vector<std::size_t> to_search;                           // rows
  std::vector<std::pair<std::size_t, std::size_t>> to_merge;    // (points searched against, row)
  std::vector<char> write(m, 0);
  for (std::size_t l = 0; l < m; ++l) {
    const detail::NeighborListStamp& st = stamp[l];
    const bool valid = st.present && st.content_hash == meshes_.meshes[l].hash && st.index_sha256 == sync.sha256 &&
                       st.index_points >= index.base_points() && st.index_points <= now;
    if (!valid) write[l] = 1;
    for (std::size_t p = 0; p < points; ++p) {
      const std::size_t row = l * points + p;
      bool again = !valid;
      for (std::size_t j = 0; j < k && !again; ++j) {
        const std::size_t id = ids[row * k + j];
        again = id != SIZE_MAX && (id >= st.index_points || !index.is_live(id));
      }
      if (again) {
        to_search.push_back(row);
        write[l] = 1;
      } else if (st.index_points < now) {
        to_merge.emplace_back(st.index_points, row);
      }
    }
  }
  report_.ann_lists_searched += to_search.size();
  report_.ann_lists_merged += to_merge.size();
  report_.ann_lists_kept += m * points - to_search.size() - to_merge.size();
  // Search (by the runner: distinct-mpi splits the queries over its ranks).
  if (!to_search.empty()) {
    const bool every_row = to_search.size() == m * points;  // in row order: searched in place
    std::vector<std::size_t> found(every_row ? 0 : to_search.size() * k);
    ProfileRunner local;
    ProfileRunner& runner = o_.runner ? *o_.runner : local;
    Status st = runner.search(index, in.x, to_search, k, checks(), o_.threads, every_row ? std::span<std::size_t>(ids) : found,
                              [&](std::size_t done, std::size_t total) {
                                if (o_.progress) o_.progress({"search" + where, done, total});
                              });
    if (!st.ok()) return st;
    for (std::size_t i = 0; i < found.size() / k; ++i) std::copy_n(found.data() + i * k, k, ids.data() + to_search[i] * k);
  }
  const std::size_t block = ProfileRunner::kSearchBlock;
  std::vector<float> q;
  std::vector<std::size_t> bid;
  // Merge, grouped by the points each list was searched against.
  std::sort(to_merge.begin(), to_merge.end());
  for (std::size_t b = 0; b < to_merge.size();) {
    std::size_t e = b;
    while (e < to_merge.size() && e - b < block && to_merge[e].first == to_merge[b].first) ++e;
    const std::size_t n = e - b;
    q.resize(n * d);
    bid.resize(n * k);
    for (std::size_t i = 0; i < n; ++i) {
      std::copy_n(in.x.data() + to_merge[b + i].second * d, d, q.data() + i * d);
      std::copy_n(ids.data() + to_merge[b + i].second * k, k, bid.data() + i * k);
    }
    if (Status st = index.merge(q, k, to_merge[b].first, bid, o_.threads); !st.ok()) return st;
    for (std::size_t i = 0; i < n; ++i) {
      std::size_t* list = ids.data() + to_merge[b + i].second * k;
      if (!std::equal(list, list + k, bid.data() + i * k)) {
        std::copy_n(bid.data() + i * k, k, list);
        write[to_merge[b + i].second / points] = 1;
      }
    }
    b = e;
  }
  {
    detail::Transaction tx(db_);
    for (std::size_t l = 0; l < m; ++l)
      if (write[l])
        detail::write_neighbor_lists(db_, ps_.id, scale, search, meshes_.meshes[l], sync.sha256, now,
                                     std::span<const std::size_t>(ids).subspan(l * points * k, points * k));
    tx.commit();
  }
  // Score every list (cheap beside a search: it depends on the labels, the lists do not).
  std::vector<std::uint32_t> nb(ids.size());
  for (std::size_t j = 0; j < ids.size(); ++j) nb[j] = ids[j] < point_mesh.size() ? point_mesh[ids[j]] : std::uint32_t(-1);
  ids = {};
  Result<std::vector<double>> scores = neighbor_distinctions(nb, k, row_mesh_, labels_, o_.measure, o_.threads);
  report_.ann_search_seconds += seconds_since(t_knn);
  if (!scores.ok()) return scores.status();
  out = std::move(*scores);
  report_.rows_ranked += out.size();
  return {};
}

}  // namespace distinct::detail
