// Approximate nearest neighbours over the descriptors of one scale (FLANN 1.9, Muja & Lowe,
// "Scalable Nearest Neighbor Algorithms for High Dimensional Data", TPAMI 2014; or faiss's
// IVF-PQ, Jegou et al., TPAMI 2011), for distinction on databases too large for exact
// all-pairs profiles (issue 4). The libraries stay implementation details: nothing here
// includes their headers.
//
// Points are numbered in insertion order from 0 and keep their number; removal is lazy (the
// point is marked and never returned again). The first base_points() points are in FLANN's
// tree; points added later are kept beside it and searched exhaustively, their results merged
// with FLANN's, until the owner rebuilds (FLANN 1.9.2's own addPoints on a loaded k-means index
// crashes: its centre chooser learns the vector length only when building). The index owns
// the vectors it searches (FLANN keeps raw pointers to them, ../shared/reference/libraries.md).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "distinct/status.h"

namespace distinct {

struct AnnParams {
  // kmeans: FLANN's hierarchical k-means tree, the default. ivfpq: faiss's inverted file with
  // product-quantized codes, its candidates re-ranked exactly (the faster index from ~2,000
  // meshes at equal agreement with exact: docs/scale.md "Which index library"). kdtree:
  // FLANN's randomized kd-trees (not reproducible, never stored).
  enum class Kind { kmeans, kdtree, ivfpq };
  // Chosen by measured recall on SHREC07 descriptors (docs/approximate.md "Approximate distinction",
  // `bench_flann`): hierarchical k-means beats randomized kd-trees at every query budget on
  // this 512-dimensional data.
  Kind kind = Kind::kmeans;
  int branching = 64;   // kmeans: children per node
  int iterations = 5;   // kmeans: Lloyd iterations per node
  int trees = 8;        // kdtree: randomized trees
  // ivfpq, 0 = chosen from the points at the build: lists ~4 sqrt(points) (at least 64, at
  // most points / 39); the largest subquantizer count up to 64 dividing the dimension; 8-bit
  // codes (fewer where the training sample is too small for 256 centres a subquantizer).
  int lists = 0;
  int subquantizers = 0;
  int bits = 0;
  int refine = 4;       // ivfpq: candidates re-ranked exactly per neighbour asked
  // Canonical text of the build parameters ('kmeans branching=64 iterations=5
  // centres=kmeans++'): an index built with other parameters is rebuilt.
  std::string describe() const;
  // The search effort a query gets by default: FLANN leaves checked (1024), or faiss lists
  // probed (16): the settings docs/scale.md measures.
  int default_checks() const { return kind == Kind::ivfpq ? 16 : 1024; }
  // The parameters describe() wrote (one of the three kinds), or nothing for other text.
  static bool parse(const std::string& text, AnnParams& out);
};

class AnnIndex {
 public:
  AnnIndex();
  AnnIndex(AnnIndex&&) noexcept;
  AnnIndex& operator=(AnnIndex&&) noexcept;
  ~AnnIndex();

  // Builds over `rows` (points x dimension, row-major; copied). Errors: invalid_argument on
  // an empty set or a size that is not a multiple of `dimension`.
  static Result<AnnIndex> build(std::span<const float> rows, std::size_t dimension, const AnnParams& params);

  // Reads an index written by save(). `dataset` holds the vectors of every point in number
  // order; its first `base_points` rows are the tree's, removed ones included with the
  // vectors they were built with (a search still visits them); removed points beside the
  // tree may hold any values. Removals are the caller's to keep: save() does not hold them,
  // so call remove() again after loading. The whole stream is checked before FLANN reads it
  // (FLANN terminates the process on a malformed stream and trusts the point numbers in it):
  // FLANN signature and version, float data, point count = base_points, dimension, every LZ4
  // block, and the tree (each point in exactly one leaf, `branching` children per inner node),
  // so a damaged stream is an error even when its checksum matches; an ivfpq index's arrays
  // are checked likewise before faiss gets them (ann/ivfpq.cpp). k-means and ivfpq indexes are
  // read back (a kd-tree's build is not reproducible and its stream is not walked).
  // Errors: corruption when a check fails, not_supported for a kd-tree, invalid_argument on a
  // bad dataset size.
  static Result<AnnIndex> load(std::span<const std::uint8_t> saved, std::vector<float> dataset, std::size_t dimension,
                               const AnnParams& params, std::size_t base_points);

  // FLANN's stream of the tree (LZ4-compressed, without the vectors); the points added since
  // the build are the caller's to keep (they are dataset rows past base_points on load).
  Result<std::vector<std::uint8_t>> save() const;

  // Appends points (numbered from points()), searched exhaustively until a rebuild.
  Status add(std::span<const float> rows);
  // Marks point `id` removed. Out-of-range ids are ignored. A removed point of the tree is
  // still visited by a search (and dropped from its results), so removing points changes
  // only the lists that held them: every other list is what a new search returns.
  void remove(std::size_t id);
  bool is_live(std::size_t id) const;  // numbered and not removed

  std::size_t points() const;       // numbered points, removed ones included
  std::size_t base_points() const;  // ... of which in FLANN's tree (the rest added since the build)
  std::size_t live() const;         // points not removed
  std::size_t dimension() const;
  // What another process needs to search this very index (distinct-mpi's searches,
  // docs/scale.md "Over MPI ranks"): load(save(), the tree's vectors then the added ones,
  // dimension(), params(), base_points()), then remove() of every point !is_live(), gives the
  // same lists from knn().
  const AnnParams& params() const;
  std::span<const float> tree_vectors() const;   // base_points() x dimension, removed ones included
  std::span<const float> added_vectors() const;  // (points() - base_points()) x dimension

  // The k nearest live points of each query (queries x dimension): ids[q * k + j] and squared
  // L2 distances dists[q * k + j], nearest first; missing results (fewer than k live points
  // reached) have id SIZE_MAX and distance +inf. `checks` bounds the leaves FLANN visits, or
  // is the lists an ivfpq index probes (its refine x k candidates by code, then re-ranked with
  // exact distances).
  // Runs on `threads` threads. Errors: invalid_argument on bad sizes.
  Status knn(std::span<const float> queries, std::size_t k, int checks, std::span<std::size_t> ids, std::span<float> dists,
             unsigned threads = 2) const;

  // Brings lists that knn() returned up to date with the points added since (numbered from
  // `from` >= base_points() on): each becomes what knn() returns now, provided no point it
  // holds was removed since (a removed point's place in a list cannot be filled from the
  // list: such a list must be searched again). `ids` as knn() wrote them. Most lists take no
  // new point, and those cost one product per point (sgemm), not a merge. Errors:
  // invalid_argument on bad sizes, `from` out of range, or a list holding a point numbered
  // from `from` on.
  Status merge(std::span<const float> queries, std::size_t k, std::size_t from, std::span<std::size_t> ids,
               unsigned threads = 2) const;

  static const char* flann_version();
  static const char* faiss_version();

 private:
  void merge_from(const float* queries, std::size_t rows, std::size_t k, std::size_t from, std::size_t* ids, float* dists,
                  bool recompute, const std::size_t* candidates = nullptr, std::size_t per = 0) const;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace distinct
