// Vertex maps (paper Sec. 3.4): the distinction of each vertex as the Gaussian-weighted mean
// of the region scores, D(v) = sum_p D(p) g(|p - v|) / sum_p g(|p - v|), sigma = 0.1 x the
// mesh radius in the paper. Several score layers (the scales) share one pass over the
// weights; the exponential is a vectorizable single-precision polynomial.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "distinct/distinction.h"

namespace distinct {

Result<std::vector<float>> vertex_map(const Mesh& mesh, std::span<const Vec3> centres, std::span<const double> scores,
                                      double sigma) {
  const std::span<const double> one[] = {scores};
  Result<std::vector<std::vector<float>>> maps = vertex_maps(mesh, centres, one, sigma);
  if (!maps.ok()) return maps.status();
  return std::move(maps->front());
}

namespace {

// exp(x) for x in [-87, 0] in single precision (Cephes expf: Cody-Waite reduction by ln 2, a
// degree-5 polynomial, the power of two built in the exponent bits; about 1 ulp), inline
// and without branches. Not valid under -ffast-math (which would fold the rounding away).
inline float exp_nonpositive(float x) {
  // Round to nearest by adding and subtracting 1.5 * 2^23.
  constexpr float magic = 12582912.0f;
  const float n = (x * 1.44269504088896341f + magic) - magic;
  const float r = (x - n * 0.693359375f) + n * 2.12194440e-4f;
  float p = 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  p = p * r * r + r + 1.0f;
  const std::uint32_t bits = std::uint32_t(std::int32_t(n) + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}

}  // namespace

Result<std::vector<std::vector<float>>> vertex_maps(const Mesh& mesh, std::span<const Vec3> centres,
                                                    std::span<const std::span<const double>> scores, double sigma) {
  if (!(sigma > 0) || !std::isfinite(sigma)) return Status(ErrorCode::invalid_argument, "vertex maps: sigma must be positive");
  for (const std::span<const double>& layer : scores)
    if (layer.size() != centres.size())
      return Status(ErrorCode::invalid_argument, "vertex maps: each score layer must have one score per centre");
  const std::size_t layers = scores.size(), n = centres.size();
  std::vector<std::vector<float>> out(layers, std::vector<float>(mesh.vertices.size(), std::numeric_limits<float>::quiet_NaN()));
  // Centres as arrays (the distance loop vectorizes), scores centre-major with NaN as 0 and
  // a 0/1 mask of which are scored. Per vertex: all squared distances, then only the centres
  // within 5 sigma (weight above exp(-12.5) = 3.7e-6; leaving out the rest changes a
  // weighted average by less than that fraction) get a weight, computed once for all layers.
  std::vector<float> cx(n), cy(n), cz(n), d2(n), value(n * layers), mask(n * layers);
  std::vector<std::uint32_t> near(n);
  std::vector<float> near_d2(n), weight(n);
  for (std::size_t k = 0; k < n; ++k) {
    cx[k] = centres[k][0];
    cy[k] = centres[k][1];
    cz[k] = centres[k][2];
    for (std::size_t j = 0; j < layers; ++j) {
      const bool scored = !std::isnan(scores[j][k]);
      value[k * layers + j] = scored ? float(scores[j][k]) : 0.0f;
      mask[k * layers + j] = scored ? 1.0f : 0.0f;
    }
  }
  const float inv = float(1.0 / (2 * sigma * sigma));
  const float cutoff = float(25 * sigma * sigma);
  const float *px = cx.data(), *py = cy.data(), *pz = cz.data();
  float* pd = d2.data();
  float* pw = weight.data();
  std::vector<float> num(layers), den(layers);
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    const float x = mesh.vertices[v][0], y = mesh.vertices[v][1], z = mesh.vertices[v][2];
    for (std::size_t k = 0; k < n; ++k) pd[k] = (px[k] - x) * (px[k] - x) + (py[k] - y) * (py[k] - y) + (pz[k] - z) * (pz[k] - z);
    std::size_t within = 0;
    for (std::size_t k = 0; k < n; ++k) {
      near[within] = std::uint32_t(k);
      near_d2[within] = pd[k];
      within += pd[k] <= cutoff;
    }
    // The exponentials over the compacted list: a branch-free loop that vectorizes.
    for (std::size_t i = 0; i < within; ++i) pw[i] = exp_nonpositive(-near_d2[i] * inv);
    std::fill(num.begin(), num.end(), 0.0f);
    std::fill(den.begin(), den.end(), 0.0f);
    for (std::size_t i = 0; i < within; ++i) {
      const float w = pw[i];
      const float* val = value.data() + near[i] * layers;
      const float* msk = mask.data() + near[i] * layers;
      for (std::size_t j = 0; j < layers; ++j) {
        num[j] += w * val[j];
        den[j] += w * msk[j];
      }
    }
    for (std::size_t j = 0; j < layers; ++j)
      if (den[j] > 0) out[j][v] = num[j] / den[j];
  }
  return out;
}

}  // namespace distinct
