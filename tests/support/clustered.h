// Clustered test points: `centres` random centres in [0, 4)^dim, each point one of them plus
// uniform noise in [0, noise) per coordinate (structure an index can exploit). Seeded.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "util/random.h"

namespace distinct::test {

inline std::vector<float> clustered_points(std::size_t n, std::size_t dim, std::size_t centres, double noise, std::uint64_t seed) {
  detail::SplitMix64 rng(seed);
  std::vector<float> c(centres * dim), out(n * dim);
  for (float& v : c) v = float(4 * rng.uniform());
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t k = rng.next() % centres;
    for (std::size_t t = 0; t < dim; ++t) out[i * dim + t] = c[k * dim + t] + float(noise * rng.uniform());
  }
  return out;
}

}  // namespace distinct::test
