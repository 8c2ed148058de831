// Vertex maps (paper Sec. 3.4): the distinction of each vertex as the Gaussian-weighted mean
// of the region scores, D(v) = sum_p D(p) g(|p - v|) / sum_p g(|p - v|), sigma = 0.1 x the
// mesh radius in the paper. Several score layers (the scales) share one pass over the
// weights; the exponential is a vectorizable single-precision polynomial.
#include <algorithm>
#include <bit>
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

// The window of the centres that get a weight, in sigma^2 beyond the nearest scored centre's
// squared distance: 36 sigma^2, i.e. d^2 - d_nearest^2 <= 36 sigma^2, where a weight is below
// exp(-18) of the nearest's (see distinct/distinction.h for the error bound).
constexpr double kWindowSigmas2 = 36.0;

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
  return p * std::bit_cast<float>(bits);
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
  // Centres as arrays padded to a multiple of kLanes (the loops vectorize; padding centres
  // are infinitely far), scores layer-major with NaN as 0 and a 0/1 mask of which are
  // scored. Per vertex: all squared distances; the nearest scored centre of each layer; then
  // a weight for every centre, zero outside the window (6 sigma further out than the
  // nearest: weight below exp(-18) = 1.5e-8 of the nearest's), taken relative to the
  // nearest so that it never underflows however far the centres are; then per layer the
  // weighted sums in kLanes partial sums. Dense loops over all centres rather than a
  // compacted list: with 128 centres the branch-free passes cost less than the compaction.
  // Squared distances in double: far from every centre (d^2 of a few R^2 against 2 sigma^2 =
  // 0.02 R^2) float32 rounding of d^2 alone would move the weights' exponents by ~1e-4.
  constexpr std::size_t kLanes = 16;
  const std::size_t np = (n + kLanes - 1) / kLanes * kLanes;
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<double> cx(np, 0.0), cy(np, 0.0), cz(np, 0.0), d2(np, kInf), nearest(layers);
  std::vector<float> value(layers * np, 0.0f), mask(layers * np, 0.0f), weight(np, 0.0f);
  for (std::size_t k = 0; k < n; ++k) {
    cx[k] = centres[k][0];
    cy[k] = centres[k][1];
    cz[k] = centres[k][2];
    for (std::size_t j = 0; j < layers; ++j) {
      const bool scored = !std::isnan(scores[j][k]);
      value[j * np + k] = scored ? float(scores[j][k]) : 0.0f;
      mask[j * np + k] = scored ? 1.0f : 0.0f;
    }
  }
  // The common case: every layer scores the same centres (a mesh's regions are scored or
  // unrankable together). Then one branch-free min over the centres finds every layer's
  // nearest scored centre; otherwise each layer's is found on its own.
  bool uniform = true;
  std::vector<double> penalty(np, 0.0);  // 0 for a centre scored in some layer (and padding), +inf otherwise
  std::vector<char> layer_scored(layers, 0);
  for (std::size_t k = 0; k < n; ++k) {
    bool any = false;
    for (std::size_t j = 0; j < layers; ++j) {
      any = any || mask[j * np + k] != 0;
      layer_scored[j] = layer_scored[j] || mask[j * np + k] != 0;
      uniform = uniform && mask[j * np + k] == mask[k];
    }
    penalty[k] = any ? 0.0 : kInf;
  }
  const float inv = float(1.0 / (2 * sigma * sigma));
  const double window = kWindowSigmas2 * sigma * sigma;
  const double *px = cx.data(), *py = cy.data(), *pz = cz.data();
  double* pd = d2.data();
  float* pw = weight.data();
  std::vector<float> offset(np, 0.0f), in_window(np, 0.0f);
  float *po = offset.data(), *pm = in_window.data();
  std::vector<float> num(layers), den(layers);
  // Weighted average of `layer` (all layers when layer == layers) over the centres within the
  // window of `base`, weights exp(-(d2 - base) / 2 sigma^2).
  // Two passes, each a loop that vectorizes (one mixing the double test and the float
  // exponential did not: it ran scalar, ~80% of a recompute's vertex-map time): the offsets
  // from the nearest in float and a 0/1 window mask, then the weights in float alone. Exactly
  // the same numbers as one pass: a weight times 1 is itself, times 0 is 0.
  auto accumulate = [&](double base, std::size_t layer) {
    const double limit = base + window;
    for (std::size_t k = 0; k < np; ++k) {
      po[k] = float(pd[k] - base);
      pm[k] = pd[k] <= limit ? 1.0f : 0.0f;
    }
    for (std::size_t k = 0; k < np; ++k) {
      const float x = std::max(-std::max(po[k], 0.0f) * inv, -87.0f);
      pw[k] = exp_nonpositive(x) * pm[k];
    }
    const std::size_t first = layer == layers ? 0 : layer, last = layer == layers ? layers : layer + 1;
    for (std::size_t j = first; j < last; ++j) {
      const float* val = value.data() + j * np;
      const float* msk = mask.data() + j * np;
      float sn[kLanes] = {}, sd[kLanes] = {};
      for (std::size_t k = 0; k < np; k += kLanes)
        for (std::size_t l = 0; l < kLanes; ++l) {
          sn[l] += pw[k + l] * val[k + l];
          sd[l] += pw[k + l] * msk[k + l];
        }
      float a = 0.0f, b = 0.0f;
      for (std::size_t l = 0; l < kLanes; ++l) {
        a += sn[l];
        b += sd[l];
      }
      num[j] = a;
      den[j] = b;
    }
  };
  for (std::size_t v = 0; v < mesh.vertices.size(); ++v) {
    const double x = mesh.vertices[v][0], y = mesh.vertices[v][1], z = mesh.vertices[v][2];
    for (std::size_t k = 0; k < n; ++k) pd[k] = (px[k] - x) * (px[k] - x) + (py[k] - y) * (py[k] - y) + (pz[k] - z) * (pz[k] - z);
    // (pd[k] for k >= n stays +inf: padding gets no weight.)
    if (uniform) {
      // In kLanes running minima (a single one does not vectorize: min is not reassociated).
      double lane[kLanes];
      std::fill(lane, lane + kLanes, kInf);
      for (std::size_t k = 0; k < np; k += kLanes)
        for (std::size_t l = 0; l < kLanes; ++l) lane[l] = std::min(lane[l], pd[k + l] + penalty[k + l]);
      const double m = *std::min_element(lane, lane + kLanes);
      for (std::size_t j = 0; j < layers; ++j) nearest[j] = layer_scored[j] ? m : kInf;
    } else {
      std::fill(nearest.begin(), nearest.end(), kInf);
      for (std::size_t k = 0; k < n; ++k)
        for (std::size_t j = 0; j < layers; ++j)
          if (mask[j * np + k] != 0 && pd[k] < nearest[j]) nearest[j] = pd[k];
    }
    // Usually every scored layer has the same nearest centre (a mesh's regions are scored or
    // unrankable together): one pass for all. Otherwise each layer on its own.
    double base = kInf;
    bool shared = true;
    for (double d : nearest)
      if (d != kInf) {
        if (base != kInf && d != base) shared = false;
        base = std::min(base, d);
      }
    if (base == kInf) continue;  // no scored region at all: no estimate
    if (shared) {
      accumulate(base, layers);
      for (std::size_t j = 0; j < layers; ++j)
        if (nearest[j] != kInf) out[j][v] = num[j] / den[j];
    } else {
      for (std::size_t j = 0; j < layers; ++j)
        if (nearest[j] != kInf) {
          accumulate(nearest[j], j);
          out[j][v] = num[j] / den[j];
        }
    }
  }
  return out;
}

}  // namespace distinct
