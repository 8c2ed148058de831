// The query side's nearest-descriptor kernels: see nearest.h (paper Sec. 3.2).
#include "retrieval/nearest.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "util/blas.h"
#include "util/norms.h"
#include "util/parallel.h"

namespace distinct::detail {

NearestPerOwner::NearestPerOwner(const float* Q, std::size_t P, std::size_t dim, std::size_t owners, std::span<float> out,
                                 unsigned threads)
    : Q_(Q), P_(P), dim_(dim), owners_(owners), out_(out), threads_(threads), block_(kBlock * dim), bn_(kBlock), qn_(P),
      owner_(kBlock) {
  std::fill(out_.begin(), out_.end(), std::numeric_limits<float>::infinity());
  for (std::size_t i = 0; i < P_; ++i) qn_[i] = squared_norm(Q_ + i * dim_, dim_);
}

void NearestPerOwner::add(const void* descriptor, std::uint32_t owner) {
  std::memcpy(block_.data() + m_ * dim_, descriptor, dim_ * sizeof(float));
  bn_[m_] = squared_norm(block_.data() + m_ * dim_, dim_);
  owner_[m_] = owner;
  if (++m_ == kBlock) flush();
}

void NearestPerOwner::flush() {
  const std::size_t m = m_;
  if (m == 0) return;
  g_.resize(P_ * m);
  cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, int(P_), int(m), int(dim_), 1.0f, Q_, int(dim_), block_.data(),
              int(dim_), 0.0f, g_.data(), int(m));
  float* row = out_.data();
  parallel_for(P_, threads_, 16, [&](std::size_t b, std::size_t e, unsigned) {
    for (std::size_t i = b; i < e; ++i)
      for (std::size_t j = 0; j < m; ++j) {
        const float d2 = std::max(0.0f, qn_[i] + bn_[j] - 2.0f * g_[i * m + j]);
        float& best = row[i * owners_ + owner_[j]];
        best = std::min(best, d2);
      }
  });
  m_ = 0;
}

void NearestPerOwner::finish() {
  flush();
  for (float& v : out_) v = std::sqrt(v);
}

void l2_distances(const float* q, const float* rows, std::size_t n, std::size_t dim, float* out) {
  for (std::size_t t = 0; t < n; ++t) {
    double a = 0;
    for (std::size_t k = 0; k < dim; ++k) a += std::pow(double(q[k]) - rows[t * dim + k], 2);
    out[t] = float(std::sqrt(a));
  }
}

}  // namespace distinct::detail
