// Fusion of retrieval distances and the query side's predicted part (docs/retrieval.md "The
// default"; paper Sec. 5's future work: "improving the selection of descriptors from
// the query shape"). Each part is normalised by its median over the query's targets, the
// scale-free combination of distances of different units (late fusion by score
// normalisation); the query's descriptors are ranked by predict_query_points (predict.cpp).
#include <algorithm>
#include <cmath>
#include <limits>

#include "retrieval/retriever.h"
#include "util/failure.h"

namespace distinct::detail {

namespace {
constexpr float kInfF = std::numeric_limits<float>::infinity();
}  // namespace

double median_except(const float* row, std::size_t n, std::size_t skip, std::vector<float>& tmp) {
  tmp.clear();
  for (std::size_t t = 0; t < n; ++t)
    if (t != skip && std::isfinite(row[t])) tmp.push_back(row[t]);
  if (tmp.empty()) return 1.0;
  std::nth_element(tmp.begin(), tmp.begin() + std::ptrdiff_t(tmp.size() / 2), tmp.end());
  const double m = tmp[tmp.size() / 2];
  return m > 0 ? m : 1.0;
}

void predicted_from_rows(const std::vector<const float*>& rows, std::size_t P, std::span<const int> labels, std::size_t self,
                         const RetrievalSettings& set, std::vector<float>& d, std::vector<float>& tmp) {
  const std::size_t n = labels.size();
  const QueryPrediction kind = set.research.predicted_kind == QueryPrediction::none ? QueryPrediction::dcg_z : set.research.predicted_kind;
  std::vector<std::uint8_t> skip(n, 0);
  if (self < n) skip[self] = 1;
  std::vector<std::pair<double, std::size_t>> ranked;  // (-prediction, scale x P + point)
  for (std::size_t s = 0; s < rows.size(); ++s) {
    Result<std::vector<double>> pr = predict_query_points(std::span<const float>(rows[s], P * n), P, labels, kind, skip);
    if (!pr.ok()) fail(pr.status().code(), pr.status().message());
    for (std::size_t p = 0; p < P; ++p)
      if (!std::isnan((*pr)[p])) ranked.emplace_back(-(*pr)[p], s * P + p);
  }
  std::sort(ranked.begin(), ranked.end());
  d.assign(n, 0.0f);
  const std::size_t take = std::min(ranked.size(), std::max<std::size_t>(1, set.research.predicted_regions));
  if (take == 0) d.assign(n, kInfF);
  for (std::size_t k = 0; k < take; ++k) {
    const float* row = rows[ranked[k].second / P] + (ranked[k].second % P) * n;
    const float med = float(median_except(row, n, self, tmp));
    for (std::size_t t = 0; t < n; ++t) d[t] += row[t] / med;
  }
}

void fuse(std::vector<float>& d, std::size_t q, const std::vector<FusionPart>& parts, std::vector<float>& tmp) {
  const double md = median_except(d.data(), d.size(), q, tmp);
  std::vector<double> scale;
  for (const FusionPart& p : parts) scale.push_back(p.weight / median_except(p.row, d.size(), q, tmp));
  for (std::size_t t = 0; t < d.size(); ++t) {
    if (!std::isfinite(d[t])) continue;
    double v = d[t] / md;
    for (std::size_t k = 0; k < parts.size(); ++k) v += scale[k] * parts[k].row[t];
    d[t] = float(v);
  }
}

}  // namespace distinct::detail
