// Greedy vertex cover of the missing profile pairs (see pair_cover.h). O(m^2) bytes and time
// per cover mesh, which is fine to a few thousand meshes.
#include "distinction/pair_cover.h"

#include <algorithm>

namespace distinct::detail {

std::vector<std::size_t> pair_cover(std::span<const char> fresh, std::size_t m, std::vector<char>& dirty) {
  dirty.assign(m, 0);
  std::vector<std::size_t> cover;
  if (fresh.size() != m * m) return cover;
  std::vector<char> missing(m * m, 0);  // upper triangle: pair {a, b} needs work
  std::vector<std::size_t> uncovered(m, 0);
  for (std::size_t a = 0; a < m; ++a)
    for (std::size_t b = 0; b < m; ++b)
      if (a != b && !fresh[a * m + b] && !missing[std::min(a, b) * m + std::max(a, b)]) {
        missing[std::min(a, b) * m + std::max(a, b)] = 1;
        ++uncovered[a];
        ++uncovered[b];
      }
  for (;;) {
    const std::size_t pick = std::size_t(std::max_element(uncovered.begin(), uncovered.end()) - uncovered.begin());
    if (m == 0 || uncovered[pick] == 0) break;
    dirty[pick] = 1;
    cover.push_back(pick);
    for (std::size_t b = 0; b < m; ++b) {
      char& pair = missing[std::min(pick, b) * m + std::max(pick, b)];
      if (b != pick && pair) {
        pair = 0;
        --uncovered[b];
      }
    }
    uncovered[pick] = 0;
  }
  std::sort(cover.begin(), cover.end());
  return cover;
}

}  // namespace distinct::detail
