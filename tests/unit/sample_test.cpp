// Stratified surface sampling (paper Sec. 3.1): counts per triangle follow area, points are
// uniform inside a triangle, results are deterministic per seed.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "distinct/sample.h"
#include "distinct/synth.h"
#include "util/random.h"

using namespace distinct;

namespace {

// A strip of disjoint right triangles whose areas span four orders of magnitude.
Mesh strip(std::vector<double>& areas) {
  Mesh m;
  detail::SplitMix64 rng(7);
  for (int t = 0; t < 200; ++t) {
    const double a = std::pow(10.0, -2 + 4 * rng.uniform());  // legs: area = a^2 / 2
    const float x = float(3 * t);
    const std::uint32_t base = std::uint32_t(m.vertices.size());
    m.vertices.push_back({x, 0, 0});
    m.vertices.push_back({x + float(a), 0, 0});
    m.vertices.push_back({x, float(a), 0});
    m.triangles.push_back({base, base + 1, base + 2});
    areas.push_back(triangle_area(m, m.triangles.size() - 1));
  }
  return m;
}

}  // namespace

TEST_CASE("points per triangle match area: chi-square and the stratification bound") {
  std::vector<double> areas;
  const Mesh m = strip(areas);
  double total = 0;
  for (double a : areas) total += a;
  SamplingOptions opt;
  opt.count = kMaxRegionPoints;
  opt.seed = 3;
  const std::vector<SurfacePoint> pts = sample_surface(m, opt).value();
  REQUIRE(pts.size() == opt.count);
  std::vector<double> counts(areas.size(), 0);
  for (const SurfacePoint& p : pts) counts[p.triangle] += 1;
  double chi2 = 0, worst = 0;
  for (std::size_t t = 0; t < areas.size(); ++t) {
    const double expected = opt.count * areas[t] / total;
    worst = std::max(worst, std::fabs(counts[t] - expected));
    if (expected > 0) chi2 += (counts[t] - expected) * (counts[t] - expected) / expected;
  }
  const double df = double(areas.size() - 1);
  MESSAGE("chi-square " << chi2 << " on " << df << " degrees of freedom; worst |count - expected| = " << worst);
  // An unstratified but correct sampler gives chi2 ~ df +- sqrt(2 df); one that ignores area
  // gives chi2 in the hundreds of thousands here.
  CHECK(chi2 < df + 5 * std::sqrt(2 * df));
  // Stratification: each triangle gets its expected share within +-2 (one stratum at each end).
  CHECK(worst < 2.0);
}

TEST_CASE("points are uniform inside a triangle") {
  Mesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  m.triangles = {{0, 1, 2}};
  SamplingOptions opt;
  opt.count = kMaxRegionPoints;
  const std::vector<SurfacePoint> pts = sample_surface(m, opt).value();
  // Four congruent sub-triangles cut at the edge midpoints each hold a quarter of the area.
  double bins[4] = {0, 0, 0, 0};
  for (const SurfacePoint& p : pts) {
    const double x = p.position[0], y = p.position[1];
    CHECK(x >= -1e-6);
    CHECK(y >= -1e-6);
    CHECK(x + y <= 1 + 1e-6);
    const int bin = x > 0.5 ? 1 : y > 0.5 ? 2 : (x + y < 0.5 ? 0 : 3);
    bins[bin] += 1;
  }
  double chi2 = 0;
  for (double b : bins) chi2 += (b - opt.count / 4.0) * (b - opt.count / 4.0) / (opt.count / 4.0);
  MESSAGE("chi-square over 4 sub-triangles: " << chi2);
  CHECK(chi2 < 16.3);  // p = 0.001 for 3 degrees of freedom
}

TEST_CASE("sampling is deterministic for a seed and changes with it, normals are unit") {
  const Mesh m = synth::example("mug").value();
  SamplingOptions a;
  a.seed = 42;
  const auto p1 = sample_surface(m, a).value(), p2 = sample_surface(m, a).value();
  a.seed = 43;
  const auto p3 = sample_surface(m, a).value();
  REQUIRE(p1.size() == 128);
  bool same = true, differs = false;
  for (std::size_t i = 0; i < p1.size(); ++i) {
    same = same && p1[i].position == p2[i].position && p1[i].normal == p2[i].normal;
    differs = differs || p1[i].position != p3[i].position;
    const auto& n = p1[i].normal;
    CHECK(std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]) == doctest::Approx(1.0).epsilon(1e-5));
  }
  CHECK(same);
  CHECK(differs);
}
