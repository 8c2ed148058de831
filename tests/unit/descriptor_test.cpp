// Harmonic Shape Descriptors (paper Sec. 3.2): the spherical-harmonic transform itself,
// an analytic case, invariance to translation, uniform scale and rotation, determinism.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "descriptor/spherical_harmonics.h"
#include "distinct/descriptor.h"
#include "distinct/synth.h"
#include "rotation_util.h"
#include "util/random.h"

using namespace distinct;
using distinct::test::random_rotation;
using distinct::test::rotate_point;

namespace {

double norm(const float* a, std::size_t n) {
  double s = 0;
  for (std::size_t i = 0; i < n; ++i) s += double(a[i]) * a[i];
  return std::sqrt(s);
}

double distance(const float* a, const float* b, std::size_t n) {
  double s = 0;
  for (std::size_t i = 0; i < n; ++i) s += (double(a[i]) - b[i]) * (double(a[i]) - b[i]);
  return std::sqrt(s);
}

// Mean over regions of |a - b| / |a|.
double mean_relative_difference(const std::vector<float>& a, const std::vector<float>& b, std::size_t dim) {
  double sum = 0;
  const std::size_t n = a.size() / dim;
  for (std::size_t r = 0; r < n; ++r) sum += distance(&a[r * dim], &b[r * dim], dim) / norm(&a[r * dim], dim);
  return sum / n;
}


}  // namespace

TEST_CASE("shell transform: a sampled Y_lm has amplitude only at order l") {
  const int B = 32, L = 16;
  detail::ShellTransform tf(B, L);
  std::vector<float> f(tf.samples_per_shell()), amp(L);
  for (int l : {0, 1, 2, 5, 9, 15})
    for (int m : {0, 1, l / 2, l}) {
      if (m > l) continue;
      // Real part of Y_lm, orthonormal: for m > 0 its norm is 1/sqrt(2).
      for (int b = 0; b < 2 * B; ++b)
        for (int a = 0; a < 2 * B; ++a) {
          const double theta = std::numbers::pi * (2 * b + 1) / (4.0 * B), phi = 2 * std::numbers::pi * a / (2 * B);
          const double x = std::cos(theta);
          // Ybar_lm via std::assoc_legendre (Condon-Shortley phase omitted, irrelevant here).
          double fact = 1;
          for (int k = l - m + 1; k <= l + m; ++k) fact *= k;
          const double nlm = std::sqrt((2 * l + 1) / (4 * std::numbers::pi) / fact);
          f[b * 2 * B + a] = float(nlm * std::assoc_legendre(l, m, x) * std::cos(m * phi));
        }
      tf.amplitudes(f.data(), 1, amp.data());
      const double expected = m == 0 ? 1.0 : 1.0 / std::sqrt(2.0);
      INFO("l=" << l << " m=" << m);
      CHECK(amp[l] == doctest::Approx(expected).epsilon(1e-4));
      for (int k = 0; k < L; ++k)
        if (k != l) CHECK(std::fabs(amp[k]) < 1e-4);
    }
}

TEST_CASE("a sphere centred in its region puts its energy in frequency 0") {
  const HarmonicShapeDescriptor hsd;
  const Mesh s = synth::sphere(0.5, 128);
  const Vec3 centre{0, 0, 0};
  std::vector<float> d(hsd.info().dimension);
  REQUIRE(hsd.describe(s, std::span(&centre, 1), 1.0, d.data()).ok());
  double e0 = 0, all = 0;
  for (int i = 0; i < 32; ++i)
    for (int l = 0; l < 16; ++l) {
      const double v = double(d[i * 16 + l]) * d[i * 16 + l];
      all += v;
      if (l == 0) e0 += v;
    }
  MESSAGE("fraction of energy at l = 0: " << e0 / all);
  CHECK(all == doctest::Approx(1.0).epsilon(1e-5));  // normalized
  CHECK(e0 / all > 0.999);
  // The energy sits on the shells near radius 0.5 (shells 13..18 of 32), not inside.
  double near = 0;
  for (int i = 12; i < 20; ++i) near += double(d[i * 16]) * d[i * 16];
  CHECK(near / all > 0.9);
}

TEST_CASE("descriptors are invariant to translation and uniform scale") {
  const HarmonicShapeDescriptor hsd;
  const Mesh m = synth::example("mug").value();
  DescribeOptions opt;
  opt.sampling.count = 16;
  const MeshDescriptors a = describe_mesh(m, hsd, opt).value();
  const double s = 3.7;
  const Vec3d t{10, -3, 5};
  const Mesh moved = synth::translated(synth::scaled(m, {s, s, s}), t);
  std::vector<Vec3> centres;
  for (const SurfacePoint& p : a.points)
    centres.push_back({float(p.position[0] * s + t[0]), float(p.position[1] * s + t[1]), float(p.position[2] * s + t[2])});
  const std::size_t dim = a.info.dimension;
  for (std::size_t k = 0; k < a.scales.size(); ++k) {
    std::vector<float> b(centres.size() * dim);
    REQUIRE(hsd.describe(moved, centres, a.scales[k] * a.frame.radius_max * s, b.data()).ok());
    std::vector<float> ak(a.at(k, 0), a.at(k, 0) + centres.size() * dim);
    const double diff = mean_relative_difference(ak, b, dim);
    MESSAGE("scale " << a.scales[k] << ": mean relative difference after translate+scale " << diff);
    CHECK(diff < 2e-3);
  }
}

TEST_CASE("descriptors are invariant to rotation (synthetic mug)") {
  const HarmonicShapeDescriptor hsd;
  const Mesh m = synth::example("mug").value();
  DescribeOptions opt;
  opt.sampling.count = 16;
  const MeshDescriptors a = describe_mesh(m, hsd, opt).value();
  const std::size_t dim = a.info.dimension, n = a.points.size();
  detail::SplitMix64 rng(11);
  // Spread of descriptors between different regions, for scale: invariance error must be a
  // small fraction of it.
  double between = 0;
  for (std::size_t i = 0; i + 1 < n; ++i) between += distance(a.at(2, i), a.at(2, i + 1), dim) / norm(a.at(2, i), dim);
  between /= double(n - 1);
  for (int trial = 0; trial < 2; ++trial) {
    const auto r = random_rotation(rng);
    Mesh rotated = m;
    for (Vec3& v : rotated.vertices) v = rotate_point(r, v);
    std::vector<Vec3> centres;
    for (const SurfacePoint& p : a.points) centres.push_back(rotate_point(r, p.position));
    for (std::size_t k = 0; k < a.scales.size(); ++k) {
      std::vector<float> b(n * dim);
      REQUIRE(hsd.describe(rotated, centres, a.scales[k] * a.frame.radius_max, b.data()).ok());
      const double diff = mean_relative_difference(std::vector<float>(a.at(k, 0), a.at(k, 0) + n * dim), b, dim);
      MESSAGE("rotation " << trial << " scale " << a.scales[k] << ": mean relative difference " << diff
                          << " (between neighbouring regions: " << between << ")");
      CHECK(diff < 0.05);  // measured 0.017-0.024; regions differ from each other by ~0.19
    }
  }
}

TEST_CASE("describe_mesh is deterministic and records what produced it") {
  const HarmonicShapeDescriptor hsd;
  const Mesh m = synth::example("torus").value();
  DescribeOptions opt;
  opt.sampling.count = 8;
  const MeshDescriptors a = describe_mesh(m, hsd, opt).value();
  const MeshDescriptors b = describe_mesh(m, hsd, opt).value();
  CHECK(a.values == b.values);
  CHECK(a.values.size() == 4 * 8 * 512);
  // Scales described on several threads: the same values.
  DescribeOptions parallel = opt;
  parallel.threads = 3;
  CHECK(describe_mesh(m, hsd, parallel).value().values == a.values);
  CHECK(a.info.kind == "hsd");
  CHECK(a.info.version == 1);
  CHECK(a.info.dimension == 512);
  CHECK(a.info.parameters.find("\"shells\":32") != std::string::npos);
  for (std::size_t s = 0; s < 4; ++s)
    for (std::size_t p = 0; p < 8; ++p) CHECK(norm(a.at(s, p), 512) == doctest::Approx(1.0).epsilon(1e-4));
}

TEST_CASE("the paper's one fine grid: grid_scale = the region's scale is the per-scale grid, bit for bit") {
  const Mesh m = synth::example("mug").value();
  DescribeOptions opt;
  opt.sampling.count = 6;
  opt.scales = {1.0};
  const HarmonicShapeDescriptor per_scale;
  const MeshDescriptors a = describe_mesh(m, per_scale, opt).value();
  HsdOptions same;
  same.grid_scale = 1.0;  // the voxel of scale 1's own grid
  const HarmonicShapeDescriptor same_grid(same);
  const MeshDescriptors b = describe_mesh(m, same_grid, opt).value();
  CHECK(b.values == a.values);
  CHECK(b.info.parameters.find("\"grid_scale\":1") != std::string::npos);
  CHECK(a.info.parameters.find("grid_scale") == std::string::npos);  // the default names no grid
  HsdOptions fine;
  fine.grid_scale = 0.25;  // the paper's: the smallest scale's voxel for every scale
  const HarmonicShapeDescriptor fine_grid(fine);
  const MeshDescriptors c = describe_mesh(m, fine_grid, opt).value();
  double moved = 0;
  for (std::size_t p = 0; p < 6; ++p) {
    CHECK(norm(c.at(0, p), 512) == doctest::Approx(1.0).epsilon(1e-4));
    moved = std::max(moved, distance(a.at(0, p), c.at(0, p), 512));
  }
  CHECK(moved > 0.05);  // a Gaussian 4x narrower relative to the region: another descriptor
  HsdOptions bad;
  bad.grid_scale = -0.25;
  CHECK(HarmonicShapeDescriptor::create(bad).status().code() == ErrorCode::invalid_argument);
  bad.grid_scale = std::nan("");
  CHECK(HarmonicShapeDescriptor::create(bad).status().code() == ErrorCode::invalid_argument);
}

TEST_CASE("different shapes give clearly different centroid descriptors") {
  const HarmonicShapeDescriptor hsd;
  auto c = [&](const char* name) { return centroid_descriptor(synth::example(name).value(), hsd).value(); };
  const auto sphere = c("sphere"), box = c("box"), torus = c("torus");
  CHECK(distance(sphere.data(), box.data(), 512) > 0.3);
  CHECK(distance(sphere.data(), torus.data(), 512) > 0.3);
}

TEST_CASE("options are validated, bad arguments are errors, not crashes") {
  HsdOptions o;
  o.frequencies = 0;
  CHECK(HarmonicShapeDescriptor::create(o).status().code() == ErrorCode::invalid_argument);
  o = {};
  o.angular_bandwidth = 8;  // below frequencies
  CHECK_FALSE(HarmonicShapeDescriptor::create(o).ok());
  o = {};
  o.max_voxels = 1000;
  auto small = HarmonicShapeDescriptor::create(o).value();
  const Mesh m = synth::example("mug").value();
  CHECK(describe_mesh(m, *small).status().code() == ErrorCode::resource_limit);
  const HarmonicShapeDescriptor hsd;
  DescribeOptions bad;
  bad.scales = {0.5, -1};
  CHECK(describe_mesh(m, hsd, bad).status().code() == ErrorCode::invalid_argument);
  const Vec3 c{0, 0, 0};
  std::vector<float> out(512);
  CHECK(hsd.describe(m, std::span(&c, 1), std::nan(""), out.data()).code() == ErrorCode::invalid_argument);
  CHECK(describe_mesh(Mesh{}, hsd).status().code() == ErrorCode::invalid_argument);
}
