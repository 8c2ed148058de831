// |v|^2 and the L2 distance from a Gram entry, shared by the matrix-product users of
// descriptor distances (retrieval, the query's profile rows): |a - b|^2 = |a|^2 + |b|^2 - 2 a.b.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace distinct::detail {

// Accumulated in double: the other half of |a - b|^2 = |a|^2 + |b|^2 - 2 a.b must be as
// exact as the products are.
inline float squared_norm(const float* v, std::size_t dim) {
  double a = 0;
  for (std::size_t k = 0; k < dim; ++k) a += double(v[k]) * v[k];
  return float(a);
}

inline float l2_from_gram(float an, float bn, float dot) { return std::sqrt(std::max(0.0f, an + bn - 2.0f * dot)); }

}  // namespace distinct::detail
