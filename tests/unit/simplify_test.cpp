// Distinction-weighted quadric simplification (paper Sec. 6.1; engine/simplify/simplify.cpp).
#include <doctest/doctest.h>

#include <cmath>

#include "distinct/sample.h"
#include "distinct/simplify.h"
#include "distinct/synth.h"

using namespace distinct;

namespace {

// Mean distance from dense samples of `original` in the half z > 0 (top) or z < 0 to `simplified`.
double half_error(const Mesh& original, const Mesh& simplified, bool top) {
  SamplingOptions so;
  so.count = 4000;
  std::vector<Vec3> pts;
  const std::vector<SurfacePoint> surface = sample_surface(original, so).value();
  for (const SurfacePoint& p : surface)
    if ((p.position[2] > 0) == top) pts.push_back(p.position);
  double sum = 0;
  for (double d : distances_to_surface(pts, simplified)) sum += d;
  return sum / double(pts.size());
}

}  // namespace

TEST_CASE("simplification reaches the face count and keeps the heavily weighted half closer") {
  const Mesh m = synth::torus(1.0, 0.4, 60, 30);  // 3,600 triangles
  SimplifyOptions plain;
  plain.target_faces = 300;
  const SimplifyResult a = simplify(m, plain).value();
  CHECK(a.mesh.triangles.size() <= 300);
  CHECK(a.mesh.triangles.size() >= 290);
  CHECK(check_mesh(a.mesh).ok());
  CHECK(a.weights.empty());
  // Weights high on the top half (z > 0), low below: the top must come out closer than with
  // plain Garland-Heckbert, the bottom farther.
  SimplifyOptions weighted = plain;
  for (const Vec3& v : m.vertices) weighted.weights.push_back(v[2] > 0 ? 1.0f : 0.05f);
  const SimplifyResult b = simplify(m, weighted).value();
  CHECK(b.mesh.triangles.size() <= 300);
  REQUIRE(b.weights.size() == b.mesh.vertices.size());
  const double top_plain = half_error(m, a.mesh, true), top_weighted = half_error(m, b.mesh, true);
  const double bottom_plain = half_error(m, a.mesh, false), bottom_weighted = half_error(m, b.mesh, false);
  MESSAGE("top half: plain " << top_plain << ", weighted " << top_weighted << "; bottom: plain " << bottom_plain
                             << ", weighted " << bottom_weighted);
  CHECK(top_weighted < 0.85 * top_plain);  // measured 0.74
  CHECK(bottom_weighted > bottom_plain);
  // A collapsed vertex keeps the larger weight: the top's vertices still carry 1.
  std::size_t heavy = 0;
  for (float w : b.weights) heavy += w == 1.0f;
  CHECK(heavy > 0);
}

TEST_CASE("polygon soups, duplicates and non-manifold input simplify without harm") {
  // Two intersecting spheres as one soup: every triangle with its own three vertices, one
  // triangle repeated, one degenerate, and a fin sharing an edge with three triangles.
  Mesh joined = synth::merged({synth::sphere(1.0, 16), synth::translated(synth::sphere(0.7, 16), {0.8, 0, 0})});
  Mesh soup;
  for (const Triangle& t : joined.triangles) {
    const std::uint32_t base = std::uint32_t(soup.vertices.size());
    for (std::uint32_t i : t) soup.vertices.push_back(joined.vertices[i]);
    soup.triangles.push_back({base, base + 1, base + 2});
  }
  soup.triangles.push_back(soup.triangles[5]);
  soup.triangles.push_back({soup.triangles[7][0], soup.triangles[7][0], soup.triangles[7][1]});
  soup.vertices.push_back({0, 0, 3});
  soup.triangles.push_back({soup.triangles[9][0], soup.triangles[9][1], std::uint32_t(soup.vertices.size() - 1)});
  SimplifyOptions o;
  o.target_faces = 200;
  const SimplifyResult r = simplify(soup, o).value();
  CHECK(r.welded > soup.vertices.size() / 2);  // the soup's copies found each other
  CHECK(r.mesh.triangles.size() >= 200);  // never below the target
  CHECK(r.mesh.triangles.size() <= 203);
  CHECK(check_mesh(r.mesh).ok());
}

TEST_CASE("simplification never goes below the target, down to the fewest triangles a mesh keeps") {
  // Before: --faces 1 gave 0 triangles, --faces 20 gave 17 (a collapse removes two or more).
  const Mesh m = synth::example("mug").value();
  for (std::size_t target : {std::size_t(1), std::size_t(2), std::size_t(3), std::size_t(20), std::size_t(21), std::size_t(101)}) {
    SimplifyOptions o;
    o.target_faces = target;
    const SimplifyResult r = simplify(m, o).value();
    CHECK_MESSAGE(r.mesh.triangles.size() >= target, target);
    CHECK_MESSAGE(r.mesh.triangles.size() <= std::max<std::size_t>(target + 3, 8), target);
    CHECK(check_mesh(r.mesh).ok());
  }
}

TEST_CASE("simplification refuses a bad face count or weights") {
  const Mesh m = synth::sphere(1.0, 12);
  SimplifyOptions o;
  CHECK(simplify(m, o).status().code() == ErrorCode::invalid_argument);  // 0 faces
  o.target_faces = m.triangles.size() + 1;
  const Status s = simplify(m, o).status();
  CHECK(s.code() == ErrorCode::invalid_argument);
  CHECK(s.message().find(std::to_string(m.triangles.size())) != std::string::npos);
  o.target_faces = 10;
  o.weights = {1, 2, 3};
  CHECK(simplify(m, o).status().code() == ErrorCode::invalid_argument);
  o.weights.assign(m.vertices.size(), std::nanf(""));
  CHECK(simplify(m, o).status().code() == ErrorCode::invalid_argument);
  CHECK(simplify(Mesh{}, SimplifyOptions{}).status().code() == ErrorCode::invalid_argument);
}
