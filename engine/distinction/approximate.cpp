// Approximate distinction (docs/approximate.md "Approximate distinction"; the paper's Sec. 7 suggests
// measures computed from a few nearest neighbours, accelerated by an index): each query
// descriptor's k nearest descriptors from an ANN index (FLANN) are mapped to their meshes,
// and the ranked list they imply is scored by neighbor_distinctions (measures.cpp), the
// meshes not met counting at their expected place. The index and the mapping come from the
// caller (the store keeps both); this file only searches and scores, block by block, so
// memory holds one block of neighbour lists.
#include <algorithm>

#include "distinct/distinction.h"

namespace distinct {

Result<std::vector<double>> approximate_distinctions(const AnnIndex& index, std::span<const float> queries,
                                                     std::span<const std::uint32_t> point_mesh,
                                                     std::span<const std::uint32_t> row_mesh, std::span<const int> labels,
                                                     const ApproximateOptions& options) {
  const std::size_t dim = index.dimension(), k = options.neighbors;
  if (k == 0 || options.checks < 1 || options.block_rows == 0)
    return Status(ErrorCode::invalid_argument, "approximate distinction: neighbours, checks and block size must be positive");
  if (dim == 0 || queries.size() != row_mesh.size() * dim)
    return Status(ErrorCode::invalid_argument, "approximate distinction: queries must be one row of the index's dimension per row_mesh entry");
  if (point_mesh.size() != index.points())
    return Status(ErrorCode::invalid_argument, "approximate distinction: point_mesh must name a mesh for every point of the index");
  for (std::uint32_t l : row_mesh)
    if (l >= labels.size()) return Status(ErrorCode::invalid_argument, "approximate distinction: a query's mesh has no label entry");
  const std::size_t rows = row_mesh.size(), block = options.block_rows;
  std::vector<double> out(rows);
  std::vector<std::size_t> ids;
  std::vector<float> dists;
  std::vector<std::uint32_t> nb;
  const std::size_t blocks = (rows + block - 1) / block;
  for (std::size_t b = 0; b < rows; b += block) {
    const std::size_t n = std::min(block, rows - b);
    ids.resize(n * k);
    dists.resize(n * k);
    if (Status st = index.knn(queries.subspan(b * dim, n * dim), k, options.checks, ids, dists, options.threads); !st.ok())
      return st;
    nb.resize(n * k);
    for (std::size_t j = 0; j < n * k; ++j) nb[j] = ids[j] < point_mesh.size() ? point_mesh[ids[j]] : std::uint32_t(-1);
    Result<std::vector<double>> sc = neighbor_distinctions(nb, k, row_mesh.subspan(b, n), labels, options.measure, options.threads);
    if (!sc.ok()) return sc.status();
    std::copy(sc->begin(), sc->end(), out.begin() + std::ptrdiff_t(b));
    if (options.progress) options.progress(b / block + 1, blocks);
  }
  return out;
}

}  // namespace distinct
