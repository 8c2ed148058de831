// Exact distinction without stored profiles (paper Sec. 3.3; docs/scale.md "Exact without
// profiles"): a region's measure depends only on the ranks of its class-mates in its list of
// every other labelled mesh, and the rank of class-mate j is j plus the other meshes ahead of
// it. So each region keeps its class-mates' keys (pass 1, class by class) and, per class-mate,
// a count of the other meshes that fall between it and the one before; each block of target
// meshes adds its counts and its distances are dropped. The distances are the profile kernel's
// (distinction/profiles.cpp: each is the smallest direct distance among a mesh's candidates,
// whatever the blocking), the keys and the order the ranker's (distinction/measures.cpp), so
// the scores are those of distinctions() over the full profile matrix, bit for bit.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "distinct/profile_runner.h"
#include "distinction/relevant_ranks.h"
#include "distinction/strict.h"
#include "util/parallel.h"

namespace distinct {
namespace {

// Meshes [begin, end) of a set, without copying.
DescriptorSet slice(const DescriptorSet& set, std::size_t begin, std::size_t end) {
  DescriptorSet out;
  out.dimension = set.dimension;
  const std::size_t r0 = set.mesh_offsets[begin];
  out.data = set.data.subspan(r0 * set.dimension, (set.mesh_offsets[end] - r0) * set.dimension);
  for (std::size_t l = begin; l <= end; ++l) out.mesh_offsets.push_back(set.mesh_offsets[l] - r0);
  return out;
}

// Adds one row's counts: the labelled meshes `targets` (indices, with their distances `d` at
// stride `stride`) that are not `own` nor of `cls`, each at the number of class-mate keys
// below its own key (none is equal: keys hold the mesh index). Those past the last class-mate
// change no rank and are not counted.
inline void count_row(const std::uint64_t* keys, std::size_t c, std::uint32_t* counts, std::size_t own, int cls,
                      std::span<const int> labels, std::size_t t_begin, std::size_t t_end, const float* d, std::size_t stride) {
  for (std::size_t l = t_begin; l < t_end; ++l) {
    const int lab = labels[l];
    if (l == own || lab < 0 || lab == cls) continue;
    const std::uint64_t k = detail::rank_key(d[(l - t_begin) * stride], l);
    const std::size_t ahead = std::size_t(std::lower_bound(keys, keys + c, k) - keys);
    if (ahead < c) ++counts[ahead];
  }
}

}  // namespace

std::vector<int> balance_owners(const std::vector<std::uint64_t>& work, int shares) {
  std::vector<std::uint64_t> load(std::size_t(std::max(1, shares)), 0);
  std::vector<int> owner(work.size());
  for (std::size_t c = 0; c < work.size(); ++c) {
    const auto least = std::min_element(load.begin(), load.end());
    owner[c] = int(least - load.begin());
    *least += work[c];
  }
  return owner;
}

Status mate_keys(const DescriptorSet& set, std::span<const int> labels, std::span<const std::size_t> meshes,
                 const ProfileOptions& options, MateKeys& out, int share, int shares) {
  if (labels.size() != set.meshes()) return Status(ErrorCode::invalid_argument, "mate keys: one label per mesh of the set");
  if (shares < 1 || share < 0 || share >= shares) return Status(ErrorCode::invalid_argument, "mate keys: share outside the shares");
  for (std::size_t k = 0; k < meshes.size(); ++k)
    if (meshes[k] >= set.meshes() || (k > 0 && meshes[k] <= meshes[k - 1]))
      return Status(ErrorCode::invalid_argument, "mate keys: ranked meshes must be ascending indices into the set");
  int classes = 0;
  for (int l : labels) classes = std::max(classes, l + 1);
  std::vector<std::vector<std::size_t>> members(static_cast<std::size_t>(classes));  // every labelled mesh per class
  for (std::size_t l = 0; l < labels.size(); ++l)
    if (labels[l] >= 0) members[std::size_t(labels[l])].push_back(l);
  out.meshes.assign(meshes.begin(), meshes.end());
  out.offsets.assign(1, 0);
  std::vector<std::size_t> row_of(meshes.size());  // first ranked row of each ranked mesh
  for (std::size_t k = 0; k < meshes.size(); ++k) {
    row_of[k] = out.offsets.size() - 1;
    const int cls = labels[meshes[k]];
    const std::size_t c = cls < 0 ? 0 : members[std::size_t(cls)].size() - 1;
    for (std::size_t r = set.mesh_offsets[meshes[k]]; r < set.mesh_offsets[meshes[k] + 1]; ++r)
      out.offsets.push_back(out.offsets.back() + c);
  }
  out.keys.assign(out.offsets.back(), 0);
  // Class by class: the class's ranked meshes against all its members.
  std::vector<std::vector<std::size_t>> ranked(static_cast<std::size_t>(classes));  // positions in `meshes`
  for (std::size_t k = 0; k < meshes.size(); ++k)
    if (labels[meshes[k]] >= 0) ranked[std::size_t(labels[meshes[k]])].push_back(k);
  std::vector<std::uint64_t> work(static_cast<std::size_t>(classes), 0);  // ranked rows x member rows
  for (int cls = 0; cls < classes; ++cls) {
    std::uint64_t q = 0, t = 0;
    for (std::size_t k : ranked[std::size_t(cls)]) q += set.mesh_offsets[meshes[k] + 1] - set.mesh_offsets[meshes[k]];
    for (std::size_t l : members[std::size_t(cls)]) t += set.mesh_offsets[l + 1] - set.mesh_offsets[l];
    work[std::size_t(cls)] = members[std::size_t(cls)].size() < 2 ? 0 : q * t;
  }
  const std::vector<int> owner = balance_owners(work, shares);
  std::vector<float> qrows, trows, d;
  std::vector<std::size_t> qmeshes;
  for (int cls = 0; cls < classes; ++cls) {
    const std::vector<std::size_t>& mem = members[std::size_t(cls)];
    const std::vector<std::size_t>& rk = ranked[std::size_t(cls)];
    if (mem.size() < 2 || rk.empty() || owner[std::size_t(cls)] != share) continue;
    qmeshes.clear();
    for (std::size_t k : rk) qmeshes.push_back(meshes[k]);
    Result<DescriptorSet> qg = gather_meshes(set, qmeshes, qrows), tg = gather_meshes(set, mem, trows);
    if (!qg.ok()) return qg.status();
    if (!tg.ok()) return tg.status();
    const DescriptorSet &q = *qg, &t = *tg;
    d.assign(q.rows() * t.meshes(), 0.0f);
    if (Status s = distance_profiles(q, t, d, options); !s.ok()) return s;
    for (std::size_t i = 0; i < rk.size(); ++i) {
      const std::size_t own = meshes[rk[i]];
      for (std::size_t p = 0; p < q.mesh_offsets[i + 1] - q.mesh_offsets[i]; ++p) {
        const std::size_t r = row_of[rk[i]] + p, qr = q.mesh_offsets[i] + p;
        std::uint64_t* k = out.keys.data() + out.offsets[r];
        for (std::size_t j = 0; j < mem.size(); ++j)
          if (mem[j] != own) *k++ = detail::rank_key(d[qr * mem.size() + j], mem[j]);
        std::sort(out.keys.data() + out.offsets[r], k);
      }
    }
  }
  return {};
}

std::vector<CountTile> count_tiles(std::size_t set_meshes, const MateKeys& mates, std::size_t tile_meshes) {
  tile_meshes = std::max<std::size_t>(1, tile_meshes);
  std::vector<CountTile> out;
  const std::size_t n = mates.meshes.size();
  if (n == set_meshes) {  // every mesh ranked: each pair of tiles once, both ways
    for (std::size_t a = 0; a < n; a += tile_meshes)
      for (std::size_t b = a; b < n; b += tile_meshes)
        out.push_back({a, std::min(n, a + tile_meshes), b, std::min(n, b + tile_meshes), b != a});
    return out;
  }
  for (std::size_t a = 0; a < n; a += tile_meshes)
    for (std::size_t b = 0; b < set_meshes; b += tile_meshes)
      out.push_back({a, std::min(n, a + tile_meshes), b, std::min(set_meshes, b + tile_meshes), false});
  return out;
}

Status count_tile(const DescriptorSet& set, std::span<const int> labels, const MateKeys& mates, const CountTile& t,
                  const ProfileOptions& options, std::span<std::uint32_t> counts) {
  const std::size_t n = mates.meshes.size();
  if (labels.size() != set.meshes() || counts.size() != mates.keys.size() || mates.offsets.empty() ||
      mates.offsets.back() != mates.keys.size())
    return Status(ErrorCode::invalid_argument, "count tile: labels, class-mates and counts do not match the set");
  if (t.q_begin >= t.q_end || t.q_end > n || t.t_begin >= t.t_end || t.t_end > set.meshes() ||
      (t.both && (n != set.meshes() || t.t_end > n)))
    return Status(ErrorCode::invalid_argument, "count tile outside the ranked meshes or the set");
  // The ranked row of each query mesh's first row.
  std::vector<std::size_t> first(t.q_end - t.q_begin + 1, 0);
  std::size_t row0 = 0;
  for (std::size_t k = 0; k < t.q_begin; ++k) row0 += set.mesh_offsets[mates.meshes[k] + 1] - set.mesh_offsets[mates.meshes[k]];
  first[0] = row0;
  for (std::size_t k = t.q_begin; k < t.q_end; ++k)
    first[k - t.q_begin + 1] = first[k - t.q_begin] + set.mesh_offsets[mates.meshes[k] + 1] - set.mesh_offsets[mates.meshes[k]];
  if (first.back() + 1 > mates.offsets.size()) return Status(ErrorCode::invalid_argument, "count tile: class-mates of too few rows");
  std::vector<float> qrows;
  const std::span<const std::size_t> qmeshes(mates.meshes.data() + t.q_begin, t.q_end - t.q_begin);
  // A tile against itself (every mesh ranked): its block pairs once, reduced both ways.
  const bool diagonal = !t.both && n == set.meshes() && t.q_begin == t.t_begin && t.q_end == t.t_end;
  const DescriptorSet tg = slice(set, t.t_begin, t.t_end);
  Result<DescriptorSet> qg = diagonal ? Result<DescriptorSet>(tg) : gather_meshes(set, qmeshes, qrows);
  if (!qg.ok()) return qg.status();
  const DescriptorSet& q = *qg;
  const std::size_t tm = tg.meshes(), qm = q.meshes();
  std::vector<float> out(q.rows() * tm), back(t.both ? tg.rows() * qm : 0);
  Status s = diagonal ? self_distance_profiles(tg, out, options)
             : t.both ? cross_distance_profiles(q, tg, out, back, options)
                      : distance_profiles(q, tg, out, options);
  if (!s.ok()) return s;
  const std::uint64_t* keys = mates.keys.data();
  // Query rows against the target meshes.
  detail::parallel_for(qm, options.threads, 1, [&](std::size_t begin, std::size_t end, unsigned) {
    for (std::size_t i = begin; i < end; ++i) {
      const std::size_t own = qmeshes[i];
      for (std::size_t p = 0; p < q.mesh_offsets[i + 1] - q.mesh_offsets[i]; ++p) {
        const std::size_t r = first[i] + p, c = mates.offsets[r + 1] - mates.offsets[r];
        if (c == 0) continue;
        count_row(keys + mates.offsets[r], c, counts.data() + mates.offsets[r], own, labels[own], labels, t.t_begin, t.t_end,
                  out.data() + (q.mesh_offsets[i] + p) * tm, 1);
      }
    }
  });
  if (!t.both) return {};
  // Target rows against the query meshes (every mesh ranked: ranked row = set row).
  detail::parallel_for(tm, options.threads, 1, [&](std::size_t begin, std::size_t end, unsigned) {
    for (std::size_t j = begin; j < end; ++j) {
      const std::size_t own = t.t_begin + j;
      for (std::size_t r = set.mesh_offsets[own]; r < set.mesh_offsets[own + 1]; ++r) {
        const std::size_t c = mates.offsets[r + 1] - mates.offsets[r];
        if (c == 0) continue;
        count_row(keys + mates.offsets[r], c, counts.data() + mates.offsets[r], own, labels[own], labels, t.q_begin, t.q_end,
                  back.data() + (r - set.mesh_offsets[t.t_begin]) * qm, 1);
      }
    }
  });
  return {};
}

Result<CountedScores> counted_scores(std::span<const int> labels, const MateKeys& mates, std::span<const std::uint32_t> counts,
                                     Measure measure) {
  if (counts.size() != mates.keys.size() || mates.offsets.empty() || mates.offsets.back() != mates.keys.size())
    return Status(ErrorCode::invalid_argument, "counted scores: counts do not match the class-mates");
  std::size_t labelled = 0;
  for (int l : labels) labelled += l >= 0;
  const std::size_t rows = mates.offsets.size() - 1;
  CountedScores out;
  out.scores.assign(rows, std::numeric_limits<double>::quiet_NaN());
  out.mate_key.assign(mates.keys.size(), 0);
  out.mate_rank.assign(mates.keys.size(), 0);
  std::vector<std::uint32_t> ranks;
  std::vector<std::pair<std::uint32_t, std::size_t>> by_mesh;  // (mesh index, sorted place)
  for (std::size_t r = 0; r < rows; ++r) {
    const std::size_t o = mates.offsets[r], c = mates.offsets[r + 1] - o;
    if (c == 0) continue;
    ranks.resize(c);
    for (std::size_t j = 0, behind = 0; j < c; ++j) {
      behind += counts[o + j];
      ranks[j] = std::uint32_t(j + behind);
    }
    // The list is every labelled mesh but the row's own (labelled: it has class-mates).
    out.scores[r] = detail::measure_value(score_relevant_ranks(ranks, labelled - 1, c), measure);
    by_mesh.clear();
    for (std::size_t j = 0; j < c; ++j) by_mesh.emplace_back(std::uint32_t(mates.keys[o + j]), j);
    std::sort(by_mesh.begin(), by_mesh.end());
    for (std::size_t s = 0; s < c; ++s) {
      out.mate_key[o + s] = std::uint32_t(mates.keys[o + by_mesh[s].second] >> 32);
      out.mate_rank[o + s] = ranks[by_mesh[s].second];
    }
  }
  return out;
}

Status ProfileRunner::counted(const DescriptorSet& set, std::span<const int> labels, std::span<const std::size_t> ranked,
                              std::size_t tile_meshes, const ProfileOptions& options, MateKeys& mates,
                              std::vector<std::uint32_t>& counts, const std::function<void(std::size_t, std::size_t)>& progress) {
  if (Status s = mate_keys(set, labels, ranked, options, mates); !s.ok()) return s;
  const std::vector<CountTile> tiles = count_tiles(set.meshes(), mates, tile_meshes);
  counts.assign(mates.keys.size(), 0);
  for (std::size_t i = 0; i < tiles.size(); ++i) {
    if (Status s = count_tile(set, labels, mates, tiles[i], options, counts); !s.ok()) return s;
    if (progress) progress(i + 1, tiles.size());
  }
  return {};
}

}  // namespace distinct
