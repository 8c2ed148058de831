// Recompute, the streamed incremental chunk (see recompute.h; paper Sec. 3.3's profiles): the
// pairs of a few meshes with every mesh, from the scale's descriptors streamed in blocks of
// whole meshes by reader connections of their own, each block computed as it comes
// (compute_cross_block: the same values, bit for bit, as the whole set's).
#include "store/recompute.h"

namespace distinct::detail {

void Recompute::stream_chunk(std::size_t scale, const std::vector<std::size_t>& mem, std::vector<float>& out,
                  std::vector<float>& back, double& read_seconds) {
  const std::size_t m = meshes_.size(), points = ps_.points, dim = ps_.dimension;
  const detail::MeshIdRanges& rg = ranges();
  std::vector<std::size_t> at(m);  // mesh -> its place in rg.order
  for (std::size_t i = 0; i < m; ++i) at[rg.order[i]] = i;
  const auto t_members = Clock::now();
  std::vector<float> members(mem.size() * points * dim);
  DescriptorSet q;
  q.dimension = dim;
  q.mesh_offsets = {0};
  if (blocks_.empty()) blocks_.resize(1);
  for (std::size_t k = 0; k < mem.size(); ++k) {
    detail::stream_scale_descriptors(db_, ps_, scale, regions_, rg, at[mem[k]], at[mem[k]] + 1, points, blocks_[0],
                                     [&](std::size_t, std::size_t, std::span<const float> rows) {
      std::copy(rows.begin(), rows.end(), members.begin() + std::ptrdiff_t(k * points * dim));
    });
    q.mesh_offsets.push_back((k + 1) * points);
  }
  q.data = members;
  const double members_seconds = seconds_since(t_members);
  std::vector<std::size_t> offsets(m + 1);
  for (std::size_t l = 0; l <= m; ++l) offsets[l] = l * points;
  out.assign(mem.size() * points * m, 0.0f);
  back.assign(m * points * mem.size(), 0.0f);
  const unsigned readers = unsigned(std::clamp<std::size_t>(o_.threads, 1, m));
  while (readers_.size() < readers) readers_.push_back(std::make_unique<detail::Connection>(db_.path(), false, true));
  if (blocks_.size() < readers) blocks_.resize(readers);
  ProfileOptions po;
  po.threads = 1;  // one per reader
  std::vector<double> reading(readers, 0.0);
  detail::run_workers(readers, [&](unsigned w) {
    std::vector<std::size_t> block_meshes;
    DescriptorSet b;
    b.dimension = dim;
    auto t = Clock::now();
    detail::stream_scale_descriptors(*readers_[w], ps_, scale, regions_, rg, m * w / readers, m * (w + 1) / readers,
                                     po.block_rows, blocks_[w],
                                     [&](std::size_t first, std::size_t last, std::span<const float> rows) {
      reading[w] += seconds_since(t);
      block_meshes.assign(rg.order.begin() + std::ptrdiff_t(first), rg.order.begin() + std::ptrdiff_t(last));
      b.data = rows;
      b.mesh_offsets.resize(last - first + 1);
      for (std::size_t i = 0; i <= last - first; ++i) b.mesh_offsets[i] = i * points;
      if (Status s = compute_cross_block(q, b, block_meshes, offsets, po, out, back); !s.ok()) fail(s.code(), s.message());
      t = Clock::now();
    });
    reading[w] += seconds_since(t);
  });
  read_seconds = members_seconds + std::accumulate(reading.begin(), reading.end(), 0.0) / readers;
}

}  // namespace distinct::detail
