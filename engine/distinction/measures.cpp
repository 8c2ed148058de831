// Distinction of a descriptor (paper Sec. 3.3): rank the other meshes by their distance in
// the descriptor's profile and score the list with a retrieval statistic; DCG is the paper's
// choice, nearest neighbour, first tier and E-measure its cheaper alternatives (statistics as
// ../shared/reference/psb-metrics.md, distinction/metrics.cpp).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <string>

#include "distinct/distinction.h"
#include "distinct/metrics.h"
#include "distinction/relevant_ranks.h"
#include "distinction/strict.h"
#include "util/parallel.h"
#include "util/text.h"

namespace distinct {

const char* measure_name(Measure m) {
  switch (m) {
    case Measure::dcg: return "dcg";
    case Measure::nearest_neighbor: return "nn";
    case Measure::first_tier: return "ft";
    case Measure::e_measure: return "e";
  }
  return "dcg";
}

bool parse_measure(const std::string& name, Measure& out) {
  return detail::parse_named(name, {Measure::dcg, Measure::nearest_neighbor, Measure::first_tier, Measure::e_measure}, measure_name, out);
}

double detail::measure_value(const RetrievalScores& s, Measure measure) {
  switch (measure) {
    case Measure::dcg: return s.dcg;
    case Measure::nearest_neighbor: return s.nearest_neighbor;
    case Measure::first_tier: return s.first_tier;
    case Measure::e_measure: return s.e_measure;
  }
  return s.dcg;
}

namespace {

double pick(const RetrievalScores& s, Measure measure) { return detail::measure_value(s, measure); }

// Scratch reused across rows of one thread. Only the ranks of the relevant meshes matter to
// every measure, so instead of sorting the whole list the ranker sorts the C relevant
// distances and counts, for each of them, the other meshes ahead of it: O(N C) comparisons
// that vectorize, against O(N log N) branchy ones for a sort. Each distance is keyed with its
// mesh index ((float bits << 32) | index: non-negative floats order as their bits), which
// gives the order "by distance, ties by mesh index" as plain integer comparisons.
struct alignas(64) Ranker {  // one per worker, on its own cache line
  std::vector<std::uint64_t> relevant, others;
  std::vector<std::uint32_t> ranks;

  static std::uint64_t key(float d, std::size_t l) { return detail::rank_key(d, l); }

  // With `mates` (c entries): each class-mate's distance bits and rank, in mesh order.
  double score(std::span<const float> profile, std::size_t own, std::span<const int> labels, Measure measure,
               detail::RelevantRank* mates = nullptr) {
    const int cls = labels[own];
    if (cls < 0) return std::numeric_limits<double>::quiet_NaN();
    relevant.clear();
    others.clear();
    for (std::size_t l = 0; l < labels.size(); ++l) {
      if (l == own || labels[l] < 0) continue;
      (labels[l] == cls ? relevant : others).push_back(key(profile[l], l));
    }
    const std::size_t c = relevant.size(), n = c + others.size();
    if (c == 0) return std::numeric_limits<double>::quiet_NaN();
    if (mates) {  // (pushed in index order)
      order_.resize(c);
      for (std::size_t j = 0; j < c; ++j) order_[j] = std::uint32_t(relevant[j]);
    }
    std::sort(relevant.begin(), relevant.end());
    // ranks[j] = j + number of other meshes ahead of the j-th relevant one.
    ranks.assign(c, 0);
    for (std::uint64_t o : others) {
      std::uint32_t ahead = 0;  // relevant meshes ahead of o
      for (std::size_t j = 0; j < c; ++j) ahead += relevant[j] < o;
      if (ahead < c) ++ranks[ahead];
    }
    for (std::size_t j = 0, behind = 0; j < c; ++j) {
      behind += ranks[j];
      ranks[j] = std::uint32_t(j + behind);
    }
    if (mates)  // a key's low half is its mesh index; order_ holds the mates' indices ascending
      for (std::size_t j = 0; j < c; ++j) {
        const auto slot = std::lower_bound(order_.begin(), order_.end(), std::uint32_t(relevant[j])) - order_.begin();
        mates[slot] = {std::uint32_t(relevant[j] >> 32), ranks[j]};
      }
    return pick(score_relevant_ranks(ranks, n, c), measure);
  }

 private:
  std::vector<std::uint32_t> order_;
};

}  // namespace

double distinction(std::span<const float> profile, std::size_t own, std::span<const int> labels, Measure measure) {
  if (profile.size() != labels.size() || own >= labels.size()) return std::numeric_limits<double>::quiet_NaN();
  Ranker r;
  return r.score(profile, own, labels, measure);
}

namespace {

// Members per class (labels >= 0).
std::vector<std::size_t> class_counts(std::span<const int> labels) {
  std::vector<std::size_t> count;
  for (int l : labels)
    if (l >= 0) {
      if (std::size_t(l) >= count.size()) count.resize(std::size_t(l) + 1, 0);
      ++count[std::size_t(l)];
    }
  return count;
}

// distinctions() and, with `ranks` and `offsets`, every row's class-mates (distinctions_with_ranks).
Result<std::vector<double>> score_rows(std::span<const float> profiles, std::size_t meshes, std::span<const std::uint32_t> row_mesh,
                                       std::span<const int> labels, Measure measure, unsigned threads,
                                       std::vector<detail::RelevantRank>* ranks, std::vector<std::size_t>* offsets) {
  if (labels.size() != meshes || profiles.size() != row_mesh.size() * meshes)
    return Status(ErrorCode::invalid_argument, "distinctions: profiles must be rows x meshes, with a label per mesh");
  for (std::uint32_t l : row_mesh)
    if (l >= meshes) return Status(ErrorCode::invalid_argument, "distinctions: a row's mesh is out of range");
  const std::size_t rows = row_mesh.size();
  if (ranks) {  // row i's class-mates: the labelled members of its mesh's class, less itself
    const std::vector<std::size_t> class_count = class_counts(labels);
    offsets->assign(rows + 1, 0);
    for (std::size_t i = 0; i < rows; ++i) {
      const int cls = labels[row_mesh[i]];
      (*offsets)[i + 1] = (*offsets)[i] + (cls < 0 ? 0 : class_count[std::size_t(cls)] - 1);
    }
    ranks->assign(offsets->back(), {});
  }
  std::vector<double> out(rows, std::numeric_limits<double>::quiet_NaN());
  std::vector<Ranker> rankers(std::max(1u, threads));  // scratch per worker
  detail::parallel_for(rows, threads, 256, [&](std::size_t begin, std::size_t end, unsigned w) {
    for (std::size_t i = begin; i < end; ++i) {
      detail::RelevantRank* mates = ranks && (*offsets)[i + 1] > (*offsets)[i] ? ranks->data() + (*offsets)[i] : nullptr;
      out[i] = rankers[w].score(profiles.subspan(i * meshes, meshes), row_mesh[i], labels, measure, mates);
    }
  });
  return out;
}

}  // namespace

Result<std::vector<double>> distinctions(std::span<const float> profiles, std::size_t meshes,
                                         std::span<const std::uint32_t> row_mesh, std::span<const int> labels,
                                         Measure measure, unsigned threads) {
  return score_rows(profiles, meshes, row_mesh, labels, measure, threads, nullptr, nullptr);
}

namespace detail {

Result<std::vector<double>> distinctions_with_ranks(std::span<const float> profiles, std::size_t meshes,
                                                    std::span<const std::uint32_t> row_mesh, std::span<const int> labels,
                                                    Measure measure, unsigned threads, std::vector<RelevantRank>& ranks,
                                                    std::vector<std::size_t>& offsets) {
  return score_rows(profiles, meshes, row_mesh, labels, measure, threads, &ranks, &offsets);
}

double rescore(std::vector<RelevantRank>& mates, std::vector<std::int64_t>& mate_ids, std::span<const ListChange> leaving,
               std::span<const ListChange> joining, std::size_t list_size, Measure measure) {
  // (key, id) orders as the ranker's (key, mesh index): indices are in id order.
  auto ahead = [](std::uint32_t ka, std::int64_t ia, std::uint32_t kb, std::int64_t ib) {
    return ka < kb || (ka == kb && ia < ib);
  };
  std::size_t kept = 0;
  for (std::size_t j = 0; j < mates.size(); ++j) {
    bool gone = false;
    std::uint32_t rank = mates[j].rank;
    for (const ListChange& x : leaving) {
      if (x.id == mate_ids[j]) gone = true;
      else if (ahead(x.key, x.id, mates[j].key, mate_ids[j])) --rank;
    }
    if (gone) continue;
    for (const ListChange& x : joining)
      if (ahead(x.key, x.id, mates[j].key, mate_ids[j])) ++rank;
    mates[kept] = {mates[j].key, rank};
    mate_ids[kept] = mate_ids[j];
    ++kept;
  }
  mates.resize(kept);
  mate_ids.resize(kept);
  if (kept == 0) return std::numeric_limits<double>::quiet_NaN();
  std::vector<std::uint32_t> ranks(kept);
  for (std::size_t j = 0; j < kept; ++j) ranks[j] = mates[j].rank;
  std::sort(ranks.begin(), ranks.end());
  return pick(score_relevant_ranks(ranks, list_size, kept), measure);
}

}  // namespace detail

Result<std::vector<double>> neighbor_distinctions(std::span<const std::uint32_t> neighbour_mesh, std::size_t k,
                                                  std::span<const std::uint32_t> row_mesh, std::span<const int> labels,
                                                  Measure measure, unsigned threads) {
  if (k == 0 || neighbour_mesh.size() != row_mesh.size() * k)
    return Status(ErrorCode::invalid_argument, "neighbour distinctions: k must be positive, the lists rows x k");
  for (std::uint32_t l : row_mesh)
    if (l >= labels.size()) return Status(ErrorCode::invalid_argument, "neighbour distinctions: a row's mesh is out of range");
  const std::size_t rows = row_mesh.size(), meshes = labels.size();
  std::vector<double> out(rows, std::numeric_limits<double>::quiet_NaN());
  // Ranked meshes (labelled ones), class sizes, and the DCG gain summed over each tail of the
  // list of the meshes other than the query's own: ranks [f, n).
  const std::vector<std::size_t> class_count = class_counts(labels);
  const std::size_t labelled = std::accumulate(class_count.begin(), class_count.end(), std::size_t(0));
  const std::size_t n = labelled > 0 ? labelled - 1 : 0;
  std::vector<double> tail(n + 1, 0.0);
  for (std::size_t p = n; p-- > 0;) tail[p] = tail[p + 1] + dcg_gain(p);
  struct alignas(64) Scratch {  // per worker, on its own cache line
    std::vector<std::uint32_t> seen, ranks;  // row that last met each mesh; ranks of relevant meshes met
  };
  std::vector<Scratch> scratch(std::max(1u, threads));
  detail::parallel_for(rows, threads, 256, [&](std::size_t begin, std::size_t end, unsigned w) {
    std::vector<std::uint32_t>& seen = scratch[w].seen;
    std::vector<std::uint32_t>& ranks = scratch[w].ranks;
    if (seen.size() != meshes) seen.assign(meshes, std::uint32_t(-1));
    for (std::size_t i = begin; i < end; ++i) {
      const std::size_t own = row_mesh[i];
      const int cls = labels[own];
      if (cls < 0 || class_count[std::size_t(cls)] < 2) continue;
      const std::size_t c = class_count[std::size_t(cls)] - 1;
      ranks.clear();
      std::size_t found = 0;
      for (std::size_t j = 0; j < k; ++j) {
        const std::uint32_t l = neighbour_mesh[i * k + j];
        if (l >= meshes || l == own || labels[l] < 0 || seen[l] == std::uint32_t(i)) continue;
        seen[l] = std::uint32_t(i);
        if (labels[l] == cls) ranks.push_back(std::uint32_t(found));
        ++found;
      }
      out[i] = pick(expected_scores(ranks, found, c - ranks.size(), n, c, tail[std::min(found, n)]), measure);
    }
  });
  return out;
}

}  // namespace distinct
