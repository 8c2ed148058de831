// Stored target sets: see target_sets.h (migrations/0008_target_sets.sql).
#include "store/target_sets.h"

#include <cstring>
#include <sstream>

#include "store/schema.h"
#include "util/huge_pages.h"
#include "util/text.h"

namespace distinct::detail {

std::string target_set_selection(const RetrievalQuery& o, const ParameterSetInfo& ps) {
  std::ostringstream k;
  k << selection_name(o.method) << "; ";
  if (o.k == 1) k << "scale " << number_text(ps.scales[scale_index(ps, o.settings.research.k1_scale)]);
  else k << (o.settings.research.max_over_scales ? "best scale" : "all scales");
  k << "; spacing " << number_text(o.settings.spacing) << "; regions " << o.settings.max_regions << "; seed " << o.settings.seed;
  if (o.settings.research.calibrate) k << "; calibrated";
  return k.str();
}

// The stored target set of `key` for targets `ids` (in order), or nothing when there is
// none, it was made from other targets or another run, or a row is malformed (derived data:
// selected afresh then). One pass, each blob copied once, straight into the matcher's arrays
// (reserved for `most` regions per target: no reallocation).
std::optional<TargetSet> read_target_set(const Connection& db, const TargetSetKey& key, const std::vector<std::int64_t>& ids,
                                         std::size_t P, std::size_t dim, std::size_t most, const std::vector<std::size_t>& scales,
                                         bool calibrated) {
  Statement head = db.prepare(statement("target_set_of"));
  head.bind(1, key.ps).bind(2, key.classification).bind(3, key.selection);
  if (!head.step()) return std::nullopt;
  const std::int64_t id = head.integer(0);
  const std::int64_t run = head.type(2) == SQLITE_NULL ? 0 : head.integer(2);
  if (head.text(1) != key.corpus_sha256 || run != key.run_id) return std::nullopt;
  const std::size_t n = ids.size(), S = scales.size(), top = scales.empty() ? 0 : *std::max_element(scales.begin(), scales.end());
  TargetSet set;
  set.selected.resize(n);
  set.values.resize(n);
  TargetPoints& T = set.targets;
  T.dim = dim;
  T.start.assign(n + 1, 0);
  T.points.reserve(n * most);
  T.desc.assign(top + 1, {});
  T.norm.assign(top + 1, {});
  if (calibrated) {
    T.scale_weight.assign(top + 1, {});
    T.alt_weight.assign(top + 1, {});
    T.alt_mesh.assign(top + 1, {});
  }
  for (std::size_t s : scales) {
    T.desc[s].reserve(n * most * dim);
    advise_huge_pages(T.desc[s].data(), n * most * dim * sizeof(float));
    T.norm[s].reserve(n * most);
  }
  Statement s = db.prepare(statement("target_set_meshes_of"));
  s.bind(1, id);
  std::size_t t = 0;
  for (; s.step(); ++t) {
    if (t >= n || s.integer(0) != ids[t]) return std::nullopt;
    const auto regions = s.blob(1), scores = s.blob(2), points = s.blob(3), desc = s.blob(4), norms = s.blob(5);
    const std::size_t k = regions.size() / sizeof(std::uint32_t);
    if (regions.size() != k * sizeof(std::uint32_t) || k > most || scores.size() != k * sizeof(double) ||
        points.size() != 6 * k * sizeof(float) || desc.size() != S * k * dim * sizeof(float) || norms.size() != S * k * sizeof(float))
      return std::nullopt;
    if (calibrated && k > 0) {
      // Per scale: k multipliers, k alternative multipliers, k nearest other-class targets.
      if (s.type(6) != SQLITE_BLOB) return std::nullopt;
      const auto cal = s.blob(6);
      if (cal.size() != 3 * S * k * sizeof(float)) return std::nullopt;
      const float* w = reinterpret_cast<const float*>(cal.data());
      const std::uint32_t* a = reinterpret_cast<const std::uint32_t*>(cal.data());
      for (std::size_t x = 0; x < S; ++x) {
        const std::size_t at = 3 * x * k;
        for (std::size_t j = 0; j < k; ++j) {
          if (!(w[at + j] >= 0) || !std::isfinite(w[at + j]) || !(w[at + k + j] >= 0) || !std::isfinite(w[at + k + j]) ||
              (a[at + 2 * k + j] >= n && a[at + 2 * k + j] != UINT32_MAX))
            return std::nullopt;
          T.scale_weight[scales[x]].push_back(w[at + j]);
          T.alt_weight[scales[x]].push_back(w[at + k + j]);
          T.alt_mesh[scales[x]].push_back(a[at + 2 * k + j]);
        }
      }
    }
    set.selected[t].resize(k);
    set.values[t].resize(k);
    T.start[t + 1] = T.start[t] + k;
    if (k == 0) continue;
    std::memcpy(set.selected[t].data(), regions.data(), regions.size());
    std::memcpy(set.values[t].data(), scores.data(), scores.size());
    for (std::uint32_t r : set.selected[t])
      if (r >= P) return std::nullopt;
    const float* pt = reinterpret_cast<const float*>(points.data());
    for (std::size_t j = 0; j < k; ++j) {
      MatchPoint m;
      for (int e = 0; e < 3; ++e) {
        m.position[e] = pt[6 * j + std::size_t(e)];
        m.normal[e] = pt[6 * j + 3 + std::size_t(e)];
      }
      T.points.push_back(m);
    }
    const float* d = reinterpret_cast<const float*>(desc.data());
    const float* nm = reinterpret_cast<const float*>(norms.data());
    for (std::size_t a = 0; a < S; ++a) {
      T.desc[scales[a]].insert(T.desc[scales[a]].end(), d + a * k * dim, d + (a + 1) * k * dim);
      T.norm[scales[a]].insert(T.norm[scales[a]].end(), nm + a * k, nm + (a + 1) * k);
    }
  }
  if (t != n) return std::nullopt;
  return set;
}

constexpr std::size_t kTargetSetsKept = 4;
void write_target_set(Connection& db, const TargetSetKey& key, const std::vector<std::int64_t>& ids,
                      const std::vector<std::size_t>& scales, const TargetSet& set) {
  const TargetPoints& T = set.targets;
  Transaction tx(db);
  db.prepare(statement("delete_target_set")).bind(1, key.ps).bind(2, key.classification).bind(3, key.selection).run();
  db.prepare(statement("delete_orphan_target_set_meshes")).run();
  Statement head = db.prepare(statement("put_target_set"));
  head.bind(1, key.ps).bind(2, key.classification).bind(3, key.selection).bind(4, key.corpus_sha256);
  if (key.run_id == 0) head.bind_null(5);
  else head.bind(5, key.run_id);
  head.run();
  const std::int64_t id = db.last_insert_rowid();
  // At most kTargetSetsKept sets per parameter set and classification, the newest: each holds
  // every target's selected descriptors (~70 MB at 907 meshes), and a user trying settings
  // would otherwise keep one per try. An evicted set is selected afresh when next used.
  db.prepare(statement("evict_target_sets"))
      .bind(1, key.ps)
      .bind(2, key.classification)
      .bind(3, std::int64_t(kTargetSetsKept))
      .run();
  Statement put = db.prepare(statement("put_target_set_mesh"));
  std::vector<float> points, desc, norms, cal;
  for (std::size_t t = 0; t < ids.size(); ++t) {
    const std::size_t first = T.start[t], k = T.start[t + 1] - first;
    points.clear();
    for (std::size_t j = 0; j < k; ++j) {
      const MatchPoint& m = T.points[first + j];
      points.insert(points.end(), {m.position[0], m.position[1], m.position[2], m.normal[0], m.normal[1], m.normal[2]});
    }
    desc.clear();
    norms.clear();
    for (std::size_t s : scales) {
      const float* d = T.desc[s].data() + first * T.dim;
      desc.insert(desc.end(), d, d + k * T.dim);
      norms.insert(norms.end(), T.norm[s].begin() + std::ptrdiff_t(first), T.norm[s].begin() + std::ptrdiff_t(first + k));
    }
    put.reset();
    put.bind(1, id).bind(2, ids[t]);
    put.bind_blob(3, set.selected[t].data(), k * sizeof(std::uint32_t));
    put.bind_blob(4, set.values[t].data(), k * sizeof(double));
    put.bind_blob(5, points.data(), points.size() * sizeof(float));
    put.bind_blob(6, desc.data(), desc.size() * sizeof(float));
    put.bind_blob(7, norms.data(), norms.size() * sizeof(float));
    if (T.scale_weight.empty()) {
      put.bind_null(8);
    } else {
      cal.clear();
      for (std::size_t s : scales) {
        const float* w1 = T.scale_weight[s].data() + first;
        const float* w2 = T.alt_weight[s].data() + first;
        const std::uint32_t* a1 = T.alt_mesh[s].data() + first;
        cal.insert(cal.end(), w1, w1 + k);
        cal.insert(cal.end(), w2, w2 + k);
        for (std::size_t j = 0; j < k; ++j) {
          float bits;
          std::memcpy(&bits, a1 + j, sizeof bits);
          cal.push_back(bits);
        }
      }
      put.bind_blob(8, cal.data(), cal.size() * sizeof(float));
    }
    put.run();
  }
  tx.commit();
}

}  // namespace distinct::detail
