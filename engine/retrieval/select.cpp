// Region selection for retrieval (paper Sec. 5: "iteratively selects the most distinctive
// remaining descriptor whose position is not closer than a Euclidean distance threshold, D,
// to the center of any previously selected descriptor") and interpolated precision for the
// precision-recall plots of Figs. 11-12 (../shared/reference/psb-metrics.md).
#include <algorithm>
#include <cmath>
#include <numeric>

#include "distinct/retrieval.h"

namespace distinct {

std::vector<std::uint32_t> select_regions(std::span<const double> scores, std::span<const Vec3> centres,
                                          double min_spacing, std::size_t max_count) {
  std::vector<std::uint32_t> order;
  const std::size_t n = std::min(scores.size(), centres.size());
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isnan(scores[i])) order.push_back(std::uint32_t(i));
  std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return scores[a] > scores[b]; });
  const double d2 = min_spacing * min_spacing;
  std::vector<std::uint32_t> taken;
  for (std::uint32_t i : order) {
    if (max_count != 0 && taken.size() >= max_count) break;
    bool far = true;
    for (std::uint32_t j : taken) {
      double s = 0;
      for (int k = 0; k < 3; ++k) {
        const double d = double(centres[i][k]) - double(centres[j][k]);
        s += d * d;
      }
      if (s < d2) {
        far = false;
        break;
      }
    }
    if (far) taken.push_back(i);
  }
  return taken;
}

std::array<double, kRecallLevels> interpolated_precision(std::span<const std::uint32_t> ranks, std::size_t class_size) {
  std::array<double, kRecallLevels> out{};
  if (class_size == 0) return out;
  const std::size_t hits = ranks.size();
  // best[h] = max precision over hits h.. (0-based hit index).
  std::vector<double> best(hits + 1, 0.0);
  for (std::size_t h = hits; h-- > 0;) best[h] = std::max(best[h + 1], double(h + 1) / double(ranks[h] + 1));
  for (std::size_t k = 0; k < kRecallLevels; ++k) {
    const double level = double(k + 1) / double(kRecallLevels);
    // Smallest number of hits whose recall reaches the level.
    std::size_t need = std::size_t(std::ceil(level * double(class_size) - 1e-9));
    need = std::max<std::size_t>(need, 1);
    out[k] = need <= hits ? best[need - 1] : 0.0;
  }
  return out;
}

}  // namespace distinct
