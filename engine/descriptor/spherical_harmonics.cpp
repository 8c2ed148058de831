// Spherical-harmonic transform on the Driscoll-Healy grid (Driscoll & Healy 1994, as in
// SpharmonicKit, which the paper uses; reference/hsd.md step 6-7).
//   a_lm = sum_b w_b Ybar_lm(theta_b) * (2 pi / 2B) sum_a f(theta_b, phi_a) e^{-i m phi_a}
// with the DH quadrature weights w_b = (2/B) sin(theta_b) sum_{k<B} sin((2k+1) theta_b)/(2k+1),
// which integrate band-limited functions exactly. Amplitude of order l:
//   sqrt(|a_l0|^2 + 2 sum_{m>=1} |a_lm|^2), rotation invariant.
#include "descriptor/spherical_harmonics.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace distinct::detail {

namespace {

// Orthonormal associated Legendre values Ybar_lm(x) = N_lm P_l^m(x), for l < L, fixed m,
// by the standard stable recurrences.
std::vector<double> normalized_legendre(int L, int m, double x) {
  std::vector<double> p(L, 0.0);
  const double s = std::sqrt(std::max(0.0, 1 - x * x));
  double pmm = std::sqrt(1.0 / (4 * std::numbers::pi));
  for (int k = 1; k <= m; ++k) pmm *= -std::sqrt((2.0 * k + 1) / (2.0 * k)) * s;
  if (m < L) p[m] = pmm;
  if (m + 1 < L) p[m + 1] = std::sqrt(2.0 * m + 3) * x * pmm;
  for (int l = m + 2; l < L; ++l) {
    const double a = std::sqrt((4.0 * l * l - 1) / (double(l) * l - double(m) * m));
    const double b = std::sqrt((double(l - 1) * (l - 1) - double(m) * m) / (4.0 * (l - 1) * (l - 1) - 1));
    p[l] = a * (x * p[l - 1] - b * p[l - 2]);
  }
  return p;
}

}  // namespace

ShellTransform::ShellTransform(int bandwidth, int orders) : B_(bandwidth), L_(orders) {
  const int n = 2 * B_;
  const double pi = std::numbers::pi;
  directions_.resize(std::size_t(3) * n * n);
  std::vector<double> theta(n), weight(n);
  for (int b = 0; b < n; ++b) {
    theta[b] = pi * (2 * b + 1) / (4.0 * B_);
    double sum = 0;
    for (int k = 0; k < B_; ++k) sum += std::sin((2 * k + 1) * theta[b]) / (2 * k + 1);
    weight[b] = 2.0 / B_ * std::sin(theta[b]) * sum;
    for (int a = 0; a < n; ++a) {
      const double phi = 2 * pi * a / n;
      const std::size_t k = std::size_t(b) * n + a, plane = std::size_t(n) * n;
      directions_[k] = static_cast<float>(std::sin(theta[b]) * std::cos(phi));
      directions_[plane + k] = static_cast<float>(std::sin(theta[b]) * std::sin(phi));
      directions_[2 * plane + k] = static_cast<float>(std::cos(theta[b]));
    }
  }
  fourier_.resize(n, 2 * L_ - 1);
  for (int a = 0; a < n; ++a) {
    const double phi = 2 * pi * a / n;
    for (int m = 0; m < L_; ++m) fourier_(a, m) = static_cast<float>(std::cos(m * phi));
    for (int m = 1; m < L_; ++m) fourier_(a, L_ - 1 + m) = static_cast<float>(std::sin(m * phi));
  }
  legendre_.resize(L_);
  const double dphi = 2 * pi / n;
  for (int m = 0; m < L_; ++m) {
    legendre_[m].resize(L_ - m, n);
    for (int b = 0; b < n; ++b) {
      const std::vector<double> p = normalized_legendre(L_, m, std::cos(theta[b]));
      for (int l = m; l < L_; ++l) legendre_[m](l - m, b) = static_cast<float>(weight[b] * dphi * p[l]);
    }
  }
}

void ShellTransform::amplitudes(const float* samples, int rows, float* out) const {
  const int n = 2 * B_;
  const int cols = 2 * L_ - 1;
  // DFT in phi for every (shell, theta) row at once.
  Eigen::Map<const RowMatrix> f(samples, Eigen::Index(rows) * n, n);
  const RowMatrix g = f * fourier_;  // (rows * 2B) x cols
  using Strided = Eigen::Map<const RowMatrix, 0, Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic>>;
  // Accumulate in an aligned temporary: Eigen splits element-wise loops into a scalar head and
  // vector (FMA) body at alignment boundaries, so accumulating in place in `out` would round
  // differently depending on where the caller's buffer happens to start.
  RowMatrix amp = RowMatrix::Zero(rows, L_);
  RowMatrix re, im;
  for (int m = 0; m < L_; ++m) {
    const Eigen::Stride<Eigen::Dynamic, Eigen::Dynamic> stride(Eigen::Index(n) * cols, cols);
    const Strided c(g.data() + m, rows, n, stride);
    re.noalias() = c * legendre_[m].transpose();  // rows x (L-m)
    const float factor = m == 0 ? 1.0f : 2.0f;
    if (m == 0) {
      amp.rightCols(L_).array() += re.array().square();
    } else {
      const Strided s(g.data() + L_ - 1 + m, rows, n, stride);
      im.noalias() = s * legendre_[m].transpose();
      amp.rightCols(L_ - m).array() += factor * (re.array().square() + im.array().square());
    }
  }
  amp = amp.array().sqrt();  // in the aligned buffer: one code path whatever `out` is
  std::copy(amp.data(), amp.data() + amp.size(), out);
}

}  // namespace distinct::detail
