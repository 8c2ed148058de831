// Strict leave-one-out distinction: see strict.h (paper Sec. 3.3 DCG, Sec. 5 evaluation).
#include "distinction/strict.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "distinct/metrics.h"
#include "util/parallel.h"

namespace distinct::detail {

std::uint64_t rank_key(float d, std::size_t l) {
  d = d + 0.0f;  // -0 -> +0
  std::uint32_t bits;
  std::memcpy(&bits, &d, sizeof bits);
  if (bits >> 31) bits = 0;
  return (std::uint64_t(bits) << 32) | std::uint64_t(l);
}

StrictScale build_strict(std::span<const float> prof, std::size_t n, std::size_t P, std::span<const int> labels,
                         std::span<const std::size_t> class_size, unsigned threads) {
  const std::size_t rows = n * P;
  StrictScale st;
  st.offset.resize(rows + 1, 0);
  for (std::size_t r = 0; r < rows; ++r) st.offset[r + 1] = st.offset[r] + class_size[std::size_t(labels[r / P])] - 1;
  st.keys.resize(st.offset.back());
  st.ranks.resize(st.offset.back());
  parallel_for(rows, threads, 256, [&](std::size_t begin, std::size_t end, unsigned) {
    std::vector<std::uint64_t> others;
    for (std::size_t r = begin; r < end; ++r) {
      const std::size_t t = r / P;
      const float* row = prof.data() + r * n;
      std::uint64_t* keys = st.keys.data() + st.offset[r];
      std::uint32_t* ranks = st.ranks.data() + st.offset[r];
      const std::size_t C = st.offset[r + 1] - st.offset[r];
      std::size_t k = 0;
      others.clear();
      for (std::size_t l = 0; l < n; ++l) {
        if (l == t) continue;
        if (labels[l] == labels[t]) keys[k++] = rank_key(row[l], l);
        else others.push_back(rank_key(row[l], l));
      }
      std::sort(keys, keys + C);
      // ranks[j] = j + number of other meshes ahead of the j-th relevant one.
      std::fill(ranks, ranks + C, 0u);
      for (std::uint64_t o : others) {
        const std::size_t ahead = std::size_t(std::lower_bound(keys, keys + C, o) - keys);
        if (ahead < C) ++ranks[ahead];
      }
      for (std::size_t j = 0, behind = 0; j < C; ++j) {
        behind += ranks[j];
        ranks[j] = std::uint32_t(j + behind);
      }
    }
  });
  return st;
}

namespace {

// Region r's class-mates' ranks with q taken out of its list, each passed to `each` in rank
// order; returns the class size left (0: unrankable, r's class then has no other member).
template <class Each>
std::size_t strict_ranks(const StrictScale& st, std::span<const float> prof, std::size_t n, std::size_t P,
                         std::span<const int> labels, std::size_t r, std::size_t q, Each&& each) {
  const std::size_t begin = st.offset[r], C = st.offset[r + 1] - begin;
  const std::uint64_t kq = rank_key(prof[r * n + q], q);
  const bool relevant = labels[q] == labels[r / P];
  if (C == 0 || (relevant && C == 1)) return 0;
  for (std::size_t j = 0; j < C; ++j) {
    const std::uint64_t k = st.keys[begin + j];
    if (k == kq) continue;  // q itself (when relevant)
    each(st.ranks[begin + j] - (k > kq ? 1u : 0u));
  }
  return relevant ? C - 1 : C;
}

}  // namespace

void dcg_tables(std::size_t n, std::vector<double>& gain, std::vector<double>& ideal) {
  if (gain.size() == n && ideal.size() == n + 1) return;
  gain.resize(n);
  ideal.assign(n + 1, 0.0);
  for (std::size_t j = 0; j < n; ++j) {
    gain[j] = dcg_gain(j);
    ideal[j + 1] = ideal[j] + gain[j];
  }
}

double strict_dcg(const StrictScale& st, std::span<const float> prof, std::size_t n, std::size_t P,
                  std::span<const int> labels, std::size_t r, std::size_t q, std::span<const double> gain,
                  std::span<const double> ideal) {
  double dcg = 0;
  const std::size_t C = strict_ranks(st, prof, n, P, labels, r, q, [&](std::uint32_t rank) { dcg += gain[rank]; });
  if (C == 0) return std::numeric_limits<double>::quiet_NaN();
  return dcg / ideal[C];
}

}  // namespace distinct::detail
