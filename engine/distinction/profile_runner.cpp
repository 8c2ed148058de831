// The chunks of an exact recompute's profiles (paper Sec. 3.3) and the runner that computes
// them in this process (distinct/profile_runner.h). distinct-mpi's runner (cli/mpi/) computes
// the same chunks with the same two functions on other ranks.
#include "distinct/profile_runner.h"

#include <algorithm>
#include <cstring>

namespace distinct {

std::vector<SymmetricChunk> symmetric_chunks(std::size_t meshes, std::size_t chunk) {
  chunk = std::max<std::size_t>(1, chunk);
  std::vector<SymmetricChunk> out;
  for (std::size_t b = 0; b < meshes; b += chunk) out.push_back({b, std::min(meshes, b + chunk)});
  return out;
}

Status compute_symmetric_chunk(const DescriptorSet& set, SymmetricChunk c, const ProfileOptions& options,
                               std::span<float> prof) {
  if (c.begin >= c.end || c.end > set.meshes())
    return Status(ErrorCode::invalid_argument, "profile chunk outside the descriptor set's meshes");
  ProfileOptions po = options;
  po.chunk_begin = c.begin;
  po.chunk_end = c.end;
  return self_distance_profiles(set, prof, po);
}

Result<DescriptorSet> gather_meshes(const DescriptorSet& set, std::span<const std::size_t> meshes, std::vector<float>& rows) {
  const std::size_t dim = set.dimension;
  rows.clear();
  DescriptorSet out;
  out.dimension = dim;
  out.mesh_offsets = {0};
  for (std::size_t l : meshes) {
    if (l >= set.meshes()) return Status(ErrorCode::invalid_argument, "descriptor set: a mesh outside the set");
    const std::size_t r0 = set.mesh_offsets[l], r1 = set.mesh_offsets[l + 1];
    rows.insert(rows.end(), set.data.begin() + std::ptrdiff_t(r0 * dim), set.data.begin() + std::ptrdiff_t(r1 * dim));
    out.mesh_offsets.push_back(out.mesh_offsets.back() + (r1 - r0));
  }
  out.data = rows;
  return out;
}

Status compute_cross_chunk(const DescriptorSet& set, std::span<const std::size_t> members,
                           const ProfileOptions& options, std::vector<float>& out, std::vector<float>& back) {
  std::vector<float> rows;
  Result<DescriptorSet> cs = gather_meshes(set, members, rows);
  if (!cs.ok()) return Status(ErrorCode::invalid_argument, "profile chunk member outside the descriptor set");
  out.assign(cs->rows() * set.meshes(), 0.0f);
  back.assign(set.rows() * cs->meshes(), 0.0f);
  return cross_distance_profiles(*cs, set, out, back, options);
}

Status compute_cross_block(const DescriptorSet& queries, const DescriptorSet& block, std::span<const std::size_t> meshes,
                           std::span<const std::size_t> offsets, const ProfileOptions& options, std::span<float> out,
                           std::span<float> back) {
  if (offsets.empty() || meshes.size() != block.meshes())
    return Status(ErrorCode::invalid_argument, "profile block: its meshes do not match its rows");
  const std::size_t m = offsets.size() - 1, qr = queries.rows(), qm = queries.meshes(), bm = block.meshes();
  if (out.size() != qr * m || back.size() != offsets.back() * qm)
    return Status(ErrorCode::invalid_argument, "profile block: outputs must hold the chunk's rows x meshes, the set's rows x members");
  for (std::size_t j = 0; j < bm; ++j)
    if (meshes[j] >= m || offsets[meshes[j] + 1] - offsets[meshes[j]] != block.mesh_offsets[j + 1] - block.mesh_offsets[j])
      return Status(ErrorCode::invalid_argument, "profile block: a mesh outside the set, or with other rows than the set's");
  std::vector<float> o(qr * bm), r(block.rows() * qm);
  if (Status s = cross_distance_profiles(queries, block, o, r, options); !s.ok()) return s;
  for (std::size_t i = 0; i < qr; ++i)
    for (std::size_t j = 0; j < bm; ++j) out[i * m + meshes[j]] = o[i * bm + j];
  for (std::size_t j = 0; j < bm; ++j)
    for (std::size_t p = 0; p < block.mesh_offsets[j + 1] - block.mesh_offsets[j]; ++p)
      std::memcpy(back.data() + (offsets[meshes[j]] + p) * qm, r.data() + (block.mesh_offsets[j] + p) * qm, qm * sizeof(float));
  return {};
}

Status ProfileRunner::symmetric(const DescriptorSet& set, const std::vector<SymmetricChunk>& chunks,
                                const ProfileOptions& options, std::span<float> prof,
                                const std::function<Status(std::size_t)>& ready) {
  for (std::size_t c = 0; c < chunks.size(); ++c) {
    if (Status s = compute_symmetric_chunk(set, chunks[c], options, prof); !s.ok()) return s;
    if (Status s = ready(c); !s.ok()) return s;
  }
  return {};
}

Status ProfileRunner::cross(const DescriptorSet& set, const std::vector<std::vector<std::size_t>>& members,
                            const ProfileOptions& options,
                            const std::function<Status(std::size_t, std::span<const float>, std::span<const float>)>& ready) {
  std::vector<float> out, back;
  for (std::size_t c = 0; c < members.size(); ++c) {
    if (Status s = compute_cross_chunk(set, members[c], options, out, back); !s.ok()) return s;
    if (Status s = ready(c, out, back); !s.ok()) return s;
  }
  return {};
}

Status ProfileRunner::check_search(const AnnIndex& index, std::span<const float> rows, std::span<const std::size_t> which,
                                   std::size_t k, std::span<const std::size_t> ids) {
  const std::size_t d = index.dimension();
  if (d == 0 || rows.size() % d != 0 || ids.size() != which.size() * k)
    return Status(ErrorCode::invalid_argument, "search: rows must be of the index's dimension, ids k per query");
  for (std::size_t r : which)
    if (r >= rows.size() / d) return Status(ErrorCode::invalid_argument, "search: a query row outside the rows");
  return {};
}

Status ProfileRunner::search(const AnnIndex& index, std::span<const float> rows, std::span<const std::size_t> which,
                             std::size_t k, int checks, unsigned threads, std::span<std::size_t> ids,
                             const std::function<void(std::size_t, std::size_t)>& progress) {
  if (Status s = check_search(index, rows, which, k, ids); !s.ok()) return s;
  const std::size_t d = index.dimension(), n = which.size();
  const std::size_t blocks = (n + kSearchBlock - 1) / kSearchBlock;
  std::vector<float> q, dists;
  for (std::size_t b = 0; b < n; b += kSearchBlock) {
    const std::size_t m = std::min(kSearchBlock, n - b);
    q.resize(m * d);
    dists.resize(m * k);
    for (std::size_t i = 0; i < m; ++i) std::copy_n(rows.data() + which[b + i] * d, d, q.data() + i * d);
    if (Status s = index.knn(q, k, checks, ids.subspan(b * k, m * k), dists, threads); !s.ok()) return s;
    if (progress) progress(b / kSearchBlock + 1, blocks);
  }
  return {};
}

}  // namespace distinct
