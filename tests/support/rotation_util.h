// Random rotations for the invariance tests (core and real-data).
#pragma once

#include <array>
#include <cmath>
#include <numbers>

#include "distinct/mesh.h"
#include "util/random.h"

namespace distinct::test {

// Uniformly random rotation matrix (row-major), from a normalized Gaussian quaternion.
inline std::array<double, 9> random_rotation(detail::SplitMix64& rng) {
  double q[4], n = 0;
  for (double& v : q) {
    v = std::sqrt(-2 * std::log(1 - rng.uniform())) * std::cos(2 * std::numbers::pi * rng.uniform());
    n += v * v;
  }
  for (double& v : q) v /= std::sqrt(n);
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
          2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
          2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
}

inline Vec3 rotate_point(const std::array<double, 9>& r, const Vec3& p) {
  return {float(r[0] * p[0] + r[1] * p[1] + r[2] * p[2]), float(r[3] * p[0] + r[4] * p[1] + r[5] * p[2]),
          float(r[6] * p[0] + r[7] * p[1] + r[8] * p[2])};
}

}  // namespace distinct::test
