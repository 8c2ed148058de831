// Distinction-weighted mesh simplification (paper Sec. 6.1): quadric-error edge collapse
// (Garland & Heckbert, "Surface Simplification Using Quadric Error Metrics", SIGGRAPH 1997)
// where an edge's error is D1 Q1(v) + D2 Q2(v), the lowest 65% of the per-vertex weights D are
// set to the smallest D, and a collapsed vertex keeps the larger D of its two. engine/simplify/.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

#include "distinct/mesh.h"
#include "distinct/status.h"

namespace distinct {

struct SimplifyOptions {
  // Stop at this many triangles, never fewer: the result holds target_faces, or a few more where
  // every remaining collapse would remove more than are left to remove (or no edge can
  // collapse without flipping a triangle).
  std::size_t target_faces = 0;
  // Per input vertex (empty: plain Garland-Heckbert). Values below the `flatten` quantile are
  // set to the smallest value (the paper: 65%); every weight is then floored at 1e-3 x the
  // largest, so that edges of equal weight are still ordered by their quadric error.
  std::vector<float> weights;
  double flatten = 0.65;
  // Boundary edges (used by one triangle) get a plane perpendicular to their triangle through
  // them, weighted this much (Garland & Heckbert Sec. 6), so open borders do not erode.
  double boundary_weight = 100;
};

struct SimplifyResult {
  Mesh mesh;
  std::vector<float> weights;      // per output vertex: its D (empty when none was given)
  std::size_t welded = 0;          // input vertices merged with an identical position first
  std::size_t collapses = 0;
};

// Vertices at identical positions are welded first (polygon soups share no vertices), then
// edges are collapsed cheapest first to the position minimizing the weighted quadric (an
// endpoint or the midpoint when that system is singular), never one that would flip a
// triangle's normal; degenerate, duplicate and non-manifold input is handled, not rejected.
// Errors: invalid_argument for an invalid mesh (check_mesh), target_faces of 0 or above the
// mesh's triangle count, weights of the wrong size or not finite.
Result<SimplifyResult> simplify(const Mesh& mesh, const SimplifyOptions& options);

}  // namespace distinct
