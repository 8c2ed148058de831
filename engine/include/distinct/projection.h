// A learned linear map of descriptors, x -> x L, fitted on one classified database and used
// on another (issue 19, item 6: "any learned component is fit without the query"). The metric
// is KISSME (Koestinger, Hirzer, Wohlhart, Roth and Bischof, "Large Scale Metric Learning from
// Equivalence Constraints", CVPR 2012): M = inv(S+) - inv(S-), where S+ and S- are the
// covariances of descriptor differences of pairs of the same and of different classes, made
// positive semi-definite by dropping its negative eigenvalues, so that |x L - y L|^2 =
// (x - y)' M (x - y). Local regions of one class are not alike part for part, so the pairs
// are mined as a matcher sees them: each sampled region with its nearest region in another
// mesh of its class (S+) and its nearest region of another class (S-), at every scale, pooled
// into one map for all scales. docs/learned-metric.md describes it, research/HISTORY.md has its measurements.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "distinct/status.h"

namespace distinct {

struct Projection {
  std::size_t input = 0, output = 0;  // L is input x output
  std::vector<float> matrix;          // row-major, input x output
  // Provenance: the content hashes (SHA-256, 64 lowercase hex) of the meshes whose class labels
  // the map was learned from, sorted and unique; empty when unknown (a format-1 file). A query
  // among them is ranked by a metric that knew its class. A store keeps the list apart (table
  // projection_training, read by Database::projection_use): its rebuilt maps leave this empty.
  std::vector<std::string> trained_on;
  // SHA-256 (hex) of the dimensions and the matrix bytes: what a parameter set records (the
  // numbers alone: provenance does not change which descriptor a map makes).
  std::string id() const;
  // out[j] = sum_i in[i] L[i][j], accumulated in i order (bitwise the same on every call).
  void apply(const float* in, float* out) const;
};

// invalid_argument unless 1 <= output <= input <= 65,536, the matrix has input x output
// finite entries, and trained_on is sorted, unique, of 64-digit lowercase hex hashes.
Status validate(const Projection& projection);

// The file format, version 2: the line "distinct-projection 2 INPUT OUTPUT MESHES\n", MESHES
// lines of one content hash each (trained_on), then INPUT x OUTPUT float32 little-endian,
// row-major. Version 1 (read, and written when trained_on is empty): "distinct-projection 1
// INPUT OUTPUT\n" and the matrix. Errors name the file: not_found / io_error / parse_error,
// not_supported for another version.
Result<Projection> read_projection(const std::string& path);
Status write_projection(const Projection& projection, const std::string& path);

// Descriptors of one scale of a classified database: rows x dim floats, the mesh of each row
// (0 .. meshes-1) and the class of each mesh (labels[mesh] >= 0; negative: unclassified,
// never mined).
struct LabelledDescriptors {
  std::size_t rows = 0, dim = 0;
  const float* values = nullptr;
  std::vector<std::uint32_t> mesh;
  std::vector<int> labels;
};

struct ProjectionLearning {
  std::size_t samples = 4000;  // regions sampled per scale, each mined for one pair of each kind
  double ridge = 1.0;          // both covariances + ridge x mean variance of S+ x I before inverting
  // Keep at most this many directions, those of the largest eigenvalues (0: every positive
  // one). 128: on SHREC07 and PSB as good as all (238-342) and half the profiles' cost.
  std::size_t rank = 128;
  std::uint64_t seed = 1;
  unsigned threads = 2;
};

struct LearnedProjection {
  Projection projection;
  std::size_t pairs = 0;        // mined pairs of each kind, over all scales
                                // (projection.output: the directions kept, > 0, at most rank)
  double scale = 1;             // factor L was multiplied by: the median distance of random
                                // pairs of regions (same scale) is what it was before the map
};

// Learns the map from every scale given (at least one, all of the same dimension).
// invalid_argument: no scales, mismatched sizes, or no region with a class-mate in another
// mesh and a region of another class (a classification of one class, or singletons only).
Result<LearnedProjection> learn_projection(const std::vector<LabelledDescriptors>& scales,
                                           const ProjectionLearning& options = {});

}  // namespace distinct
