// Distinction (paper Sec. 3.3-3.4): distance profiles (each descriptor's distance to every
// mesh: the min over that mesh's descriptors of the same scale), retrieval-measure
// distinction of each descriptor from its profile, and Gaussian vertex maps.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <span>
#include <vector>

#include "distinct/ann.h"
#include "distinct/mesh.h"
#include "distinct/sample.h"
#include "distinct/status.h"

namespace distinct {

// The descriptors of one scale of a set of meshes, rows grouped by mesh: mesh l owns rows
// [mesh_offsets[l], mesh_offsets[l+1]). `data` is rows x dimension, row-major.
struct DescriptorSet {
  std::span<const float> data;
  std::size_t dimension = 0;
  std::vector<std::size_t> mesh_offsets;  // meshes + 1 entries, first 0, last rows
  std::size_t meshes() const { return mesh_offsets.empty() ? 0 : mesh_offsets.size() - 1; }
  std::size_t rows() const { return mesh_offsets.empty() ? 0 : mesh_offsets.back(); }
};

// Threads and OpenBLAS: the profile functions below run `threads` workers, each calling a
// single-threaded sgemm. OpenBLAS's thread count is process-wide, so while any of them runs
// it is set to 1, and the caller's setting is restored when the last running one returns
// (also on error). Other threads of the process that call OpenBLAS meanwhile get 1 thread.
struct ProfileOptions {
  unsigned threads = 2;            // worker threads (each runs a single-threaded sgemm)
  std::size_t block_rows = 2048;   // target rows per block (whole meshes per block)
  // self_distance_profiles only: compute just the pairs of meshes [chunk_begin, chunk_end)
  // with meshes >= chunk_begin, i.e. rows of the chunk x columns >= chunk_begin and rows >=
  // chunk_begin x the chunk's columns. Successive chunks fill the whole matrix.
  std::size_t chunk_begin = 0;
  std::size_t chunk_end = SIZE_MAX;
};

// Distance profiles of `queries` against `targets`: out[i * targets.meshes() + l] =
// min over target mesh l's rows b of |q_i - x_b| (L2). Exact, by blocked matrix products
// |a|^2 + |b|^2 - 2 a.b reduced to the per-mesh minimum inside each block; the full
// descriptor-by-descriptor matrix is never held. Errors: invalid_argument on bad shapes.
Status distance_profiles(const DescriptorSet& queries, const DescriptorSet& targets, std::span<float> out,
                         const ProfileOptions& options = {});

// Both directions from one pass over the distances: `out` as distance_profiles(queries,
// targets) and reverse[j * queries.meshes() + k] = min over query mesh k's rows i of
// |x_j - q_i| for each target row j (what distance_profiles(targets, queries) gives, at half
// the cost). Used when k meshes are added to m: k x m products instead of 2 k x m.
Status cross_distance_profiles(const DescriptorSet& queries, const DescriptorSet& targets, std::span<float> out,
                               std::span<float> reverse, const ProfileOptions& options = {});

// The same for a set against itself, computing each pair of blocks once (distances are
// symmetric). The own-mesh column is the distance to the own mesh's other descriptors
// (0 for the descriptor itself); rankings skip it.
Status self_distance_profiles(const DescriptorSet& set, std::span<float> out, const ProfileOptions& options = {});

// Which retrieval statistic of the ranked list is the distinction (DCG is the paper's).
enum class Measure { dcg, nearest_neighbor, first_tier, e_measure };
const char* measure_name(Measure m);
bool parse_measure(const std::string& name, Measure& out);  // "dcg", "nn", "ft", "e"

// Distinction of a descriptor of mesh `own` from its profile row (`profile[l]` = distance to
// mesh l): rank every other mesh with a label >= 0 by distance (ties by mesh index) and score
// the list for `labels[own]`. A descriptor whose class has no other labelled member cannot be
// ranked: the result is NaN (stored as NULL); so it is when profile.size() != labels.size()
// or own is out of range.
double distinction(std::span<const float> profile, std::size_t own, std::span<const int> labels, Measure measure);

// Distinction of every row of a profile matrix (rows x meshes), `row_mesh[i]` its mesh.
// Errors: invalid_argument unless profiles.size() == row_mesh.size() x meshes, labels.size()
// == meshes and every row_mesh[i] < meshes.
Result<std::vector<double>> distinctions(std::span<const float> profiles, std::size_t meshes,
                                         std::span<const std::uint32_t> row_mesh, std::span<const int> labels,
                                         Measure measure, unsigned threads = 2);

// Approximate distinction (`distinct recompute --approx`) from nearest-neighbour lists
// instead of full profiles: row i's k nearest descriptors found (by FLANN) belong to meshes
// neighbour_mesh[i * k + j], nearest first (UINT32_MAX: no result). The meshes ranked first
// are those met in that order (own mesh and unlabelled meshes skipped, each mesh at its first,
// i.e. nearest, descriptor); every ranked mesh not met follows in unknown order and counts at
// its expected place (expected_scores): the measure's mean over the remaining ranks. NaN
// where the descriptor cannot be ranked, as in distinctions(). Errors: invalid_argument unless
// k > 0, neighbour_mesh.size() == row_mesh.size() x k and every row_mesh[i] < labels.size().
Result<std::vector<double>> neighbor_distinctions(std::span<const std::uint32_t> neighbour_mesh, std::size_t k,
                                                  std::span<const std::uint32_t> row_mesh, std::span<const int> labels,
                                                  Measure measure, unsigned threads = 2);

// Approximate distinction in one call: search `index` for each row of `queries` and score the
// lists with neighbor_distinctions (the store's `recompute --approx` keeps the lists instead,
// so that later runs search only what changed). `point_mesh[p]` is the mesh of index point p (UINT32_MAX: a
// point of no ranked mesh, e.g. removed), `row_mesh[i]` the mesh of query row i, `labels`
// the class per mesh as in distinctions(). Searched in blocks of `block_rows` queries.
struct ApproximateOptions {
  std::size_t neighbors = 256;   // nearest descriptors per query (k)
  int checks = 1024;             // FLANN leaves visited per query
  Measure measure = Measure::dcg;
  unsigned threads = 2;
  std::size_t block_rows = 8192;  // queries searched and scored at a time (memory: block x k)
  std::function<void(std::size_t done, std::size_t total)> progress;  // blocks
};
// Errors: invalid_argument on inconsistent sizes, or as AnnIndex::knn.
Result<std::vector<double>> approximate_distinctions(const AnnIndex& index, std::span<const float> queries,
                                                     std::span<const std::uint32_t> point_mesh,
                                                     std::span<const std::uint32_t> row_mesh, std::span<const int> labels,
                                                     const ApproximateOptions& options = {});

// Vertex map (Sec. 3.4): D(v) = sum_p D(p) g(|p - v|) / sum_p g(|p - v|), g Gaussian with
// `sigma`; regions whose score is NaN are ignored. Weights are taken relative to the vertex's
// nearest scored region, so a vertex far from every region gets the (well-defined) Gaussian
// average, dominated by its nearest regions, never NaN. Regions whose squared distance
// exceeds the nearest's by more than 36 sigma^2 weigh less than exp(-18) = 1.5e-8 of the
// nearest and are left out: the value then differs from the full average by less than
// 1.5e-8 x (regions left out) x (score range), e.g. < 2e-6 with 128 regions, < 3e-4 at the
// 16,384 maximum, plus float32 rounding. NaN only where a layer has no scored region at all.
// Only the mesh's vertices are read (triangles may be empty). Errors: invalid_argument when sigma is not positive or
// scores.size() != centres.size().
Result<std::vector<float>> vertex_map(const Mesh& mesh, std::span<const Vec3> centres, std::span<const double> scores,
                                      double sigma);

// Vertex maps of several score layers (e.g. the scales) over the same centres at once: the
// Gaussian weights are computed once. Result[j] equals vertex_map(mesh, centres, scores[j], sigma).
Result<std::vector<std::vector<float>>> vertex_maps(const Mesh& mesh, std::span<const Vec3> centres,
                                                    std::span<const std::span<const double>> scores, double sigma);

}  // namespace distinct
