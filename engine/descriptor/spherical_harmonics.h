// Spherical-harmonic amplitudes of functions sampled on concentric shells (Kazhdan,
// Funkhouser, Rusinkiewicz 2003; reference/hsd.md steps 5-7). Each shell is sampled on the
// Driscoll-Healy grid theta_b = pi(2b+1)/(4B), phi_a = 2 pi a/(2B); the transform is an
// FFT-free matrix formulation: a DFT in phi as one matrix product, then a weighted Legendre
// sum per order m, also as matrix products. Orthonormal Y_lm.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace distinct::detail {

class ShellTransform {
 public:
  // bandwidth B (samples 2B x 2B per shell), L orders kept (l < L). REQUIRES: 1 <= L <= B.
  ShellTransform(int bandwidth, int orders);

  int bandwidth() const { return B_; }
  int orders() const { return L_; }
  int samples_per_shell() const { return 4 * B_ * B_; }
  // Unit directions of the angular samples, theta-major (index b * 2B + a), one array per axis.
  const float* direction_x() const { return directions_.data(); }
  const float* direction_y() const { return directions_.data() + samples_per_shell(); }
  const float* direction_z() const { return directions_.data() + 2 * samples_per_shell(); }

  // `samples`: rows shells, each 2B x 2B (theta-major). Writes rows x L amplitudes
  // sqrt(sum_m |a_lm|^2) to `amplitudes` (row-major).
  void amplitudes(const float* samples, int rows, float* amplitudes) const;

 private:
  using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  int B_, L_;
  std::vector<float> directions_;    // x[4B^2], then y[4B^2], then z[4B^2]
  RowMatrix fourier_;                // 2B x (2L-1): cos(m phi_a), m = 0..L-1, then sin(m phi_a), m = 1..L-1
  std::vector<RowMatrix> legendre_;  // per m: (L-m) x 2B, w_b * dphi * Ybar_lm(theta_b)
};

}  // namespace distinct::detail
