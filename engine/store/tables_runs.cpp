// Typed reads and writes of a distinction run's tables (see tables.h; sql/statements.sql): the
// run, its scores, class-mate ranks, the meshes removed since, and vertex maps.
#include "store/tables.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <numeric>

#include "store/schema.h"
#include "util/failure.h"
#include "util/huge_pages.h"
#include "util/text.h"

namespace distinct::detail {
namespace {

Statement named(const Connection& db, const char* name) { return db.prepare(statement(name)); }

std::string json_list(std::span<const std::size_t> values) {
  std::string s = "[";
  for (std::size_t i = 0; i < values.size(); ++i) s += (i ? "," : "") + std::to_string(values[i]);
  return s + "]";
}

}  // namespace

std::optional<StoredRun> find_run(const Connection& db, const RunKey& key) {
  Statement s = named(db, "find_run");
  s.bind(1, key.parameter_set).bind(2, key.classification).bind(3, key.measure).bind(4, key.method).bind(5, key.neighbors);
  if (!s.step()) return std::nullopt;
  StoredRun run{s.integer(0), {s.integer(1), s.text(2), s.real(3), {}}};
  const auto labels = s.blob(6);
  if (!labels.empty() && labels.size() % sizeof(std::int64_t) == 0) {
    run.inputs.labels.resize(labels.size() / sizeof(std::int64_t));
    std::memcpy(run.inputs.labels.data(), labels.data(), labels.size());
  }
  return run;
}

std::vector<RunRow> runs_for(const Connection& db, std::int64_t parameter_set, std::int64_t classification,
                             const std::string& measure, const std::string& method) {
  std::vector<RunRow> out;
  Statement s = named(db, "runs_of");
  s.bind(1, parameter_set).bind(2, classification).bind(3, measure);
  while (s.step()) {
    const std::string m = s.text(3);
    if (!method.empty() && m != method && !(method == "approx" && m.rfind("approx", 0) == 0)) continue;
    out.push_back({s.integer(0), s.text(1), s.text(2), m, s.text(5), s.text(6), s.integer(4), s.real(7)});
  }
  // Fresh first, keeping newest first within each group. (Sorting here rather than in SQL:
  // an ORDER BY on the view's state would evaluate its fingerprint check once more per run.)
  std::stable_partition(out.begin(), out.end(), [](const RunRow& r) { return r.state == "fresh"; });
  return out;
}

std::int64_t upsert_run(const Connection& db, const RunKey& key, const RunInputs& in, std::optional<std::int64_t> existing) {
  const std::size_t label_bytes = in.labels.size() * sizeof(std::int64_t);
  if (existing) {
    named(db, "update_run").bind(4, in.classification_version).bind(5, in.fingerprint).bind(6, in.sigma).bind(9, *existing)
        .bind_blob(10, in.labels.data(), label_bytes).run();
    return *existing;
  }
  named(db, "insert_run").bind(1, key.parameter_set).bind(2, key.classification).bind(3, key.measure)
      .bind(4, in.classification_version).bind(5, in.fingerprint).bind(6, in.sigma).bind(7, key.method).bind(8, key.neighbors)
      .bind_blob(10, in.labels.data(), label_bytes).run();
  return db.last_insert_rowid();
}

void set_run_labels(const Connection& db, std::int64_t run, std::span<const std::int64_t> labels) {
  named(db, "set_run_labels").bind(1, run).bind_blob(2, labels.data(), labels.size() * sizeof(std::int64_t)).run();
}

std::size_t run_score_count(const Connection& db, std::int64_t run) {
  Statement n = named(db, "run_score_count");
  n.bind(1, run);
  n.step();
  return std::size_t(n.integer(0));
}

void drop_run_scales(const Connection& db, std::int64_t run, std::span<const std::size_t> kept, bool keep_maps) {
  const std::string list = json_list(kept);
  named(db, "drop_run_scale_scores").bind(1, run).bind(2, list).run();
  named(db, "drop_run_scale_maps").bind(1, run).bind(2, list).bind(3, std::int64_t(keep_maps)).run();
}

std::vector<std::vector<double>> read_run_scores(const Connection& db, std::int64_t run, std::size_t scales,
                                                 std::span<const std::size_t> computed, const RegionTable& regions,
                                                 const RankedMeshes& meshes, RunLeftovers& leftovers) {
  std::vector<std::vector<double>> old(scales);
  for (std::size_t scale : computed) old[scale].assign(regions.ids.size(), kAbsent);
  leftovers.run = run;
  {
    Statement s = named(db, "run_scores");
    s.bind(1, run);
    while (s.step()) {
      auto it = regions.row_of.find(s.integer(0));
      const std::size_t scale = std::size_t(s.integer(1));
      if (it == regions.row_of.end() || scale >= scales) {
        leftovers.scores.emplace_back(s.integer(0), s.integer(1));
        continue;
      }
      if (old[scale].empty()) continue;
      old[scale][it->second] = s.type(2) == SQLITE_NULL ? std::numeric_limits<double>::quiet_NaN() : s.real(2);
    }
  }
  {
    Statement v = named(db, "run_map_meshes");
    v.bind(1, run);
    while (v.step())
      if (meshes.find(v.integer(0)) == SIZE_MAX) leftovers.map_meshes.push_back(v.integer(0));
  }
  std::sort(leftovers.map_meshes.begin(), leftovers.map_meshes.end());
  leftovers.map_meshes.erase(std::unique(leftovers.map_meshes.begin(), leftovers.map_meshes.end()), leftovers.map_meshes.end());
  return old;
}

void drop_run_leftovers(const Connection& db, const RunLeftovers& leftovers) {
  Statement del = named(db, "delete_run_score");
  for (const auto& [region, scale] : leftovers.scores) {
    del.reset();
    del.bind(1, leftovers.run).bind(2, region).bind(3, scale).run();
  }
  Statement vdel = named(db, "delete_run_maps_of_mesh");
  for (std::int64_t id : leftovers.map_meshes) {
    vdel.reset();
    vdel.bind(1, leftovers.run).bind(2, id).run();
  }
}

ScoreWriter::ScoreWriter(const Connection& db, std::int64_t run)
    : insert_(named(db, "insert_score")), update_(named(db, "update_score")), run_(run) {}

void ScoreWriter::put(std::int64_t region, std::size_t scale, double value, bool existed) {
  Statement& st = existed ? update_ : insert_;
  st.reset();
  st.bind(1, run_).bind(2, region).bind(3, std::int64_t(scale));
  if (std::isnan(value)) st.bind_null(4);
  else st.bind(4, value);
  st.run();
}

RunRanks read_run_ranks(const Connection& db, std::int64_t run, std::size_t scales) {
  RunRanks out;
  Statement s = named(db, "run_ranks_of");
  s.bind(1, run);
  while (s.step()) {
    const auto keys = s.blob(1), ranks = s.blob(2);
    // Blobs that do not fit each other or the scales are left out: that mesh is ranked from
    // its rows.
    const std::size_t n = keys.size() / 4, width = n == 0 ? 0 : ranks.size() / n;
    if (scales == 0 || keys.size() % 4 != 0 || n % scales != 0 || ranks.size() != n * width || (n > 0 && width != 2 && width != 4))
      continue;
    StoredRanks& r = out[s.integer(0)];
    r.keys.assign(keys.begin(), keys.end());
    r.places.assign(ranks.begin(), ranks.end());
    r.each = n / scales;
    r.width = width;
  }
  return out;
}

void StoredRanks::entries(std::size_t scale, std::size_t first, std::size_t n, std::vector<RelevantRank>& out) const {
  if (first + n > each) fail(ErrorCode::internal, "class-mate ranks read past their scale");
  out.resize(n);
  const std::size_t at = scale * each + first;
  for (std::size_t i = 0; i < n; ++i) std::memcpy(&out[i].key, keys.data() + 4 * (at + i), 4);
  if (width == 2) {
    for (std::size_t i = 0; i < n; ++i) {
      std::uint16_t r;
      std::memcpy(&r, places.data() + 2 * (at + i), 2);
      out[i].rank = r;
    }
  } else {
    for (std::size_t i = 0; i < n; ++i) std::memcpy(&out[i].rank, places.data() + 4 * (at + i), 4);
  }
}

void write_run_ranks(const Connection& db, std::int64_t run, std::int64_t mesh,
                     std::span<const std::vector<RelevantRank>* const> scales, bool keys) {
  static const char none = 0;  // (a null pointer would bind NULL: a mesh alone in its class has no mates)
  std::size_t n = 0;
  std::uint32_t most = 0;
  for (const std::vector<RelevantRank>* e : scales) {
    n += e->size();
    for (const RelevantRank& r : *e) most = std::max(most, r.rank);
  }
  const std::size_t width = most < 65536 ? 2 : 4;
  std::vector<unsigned char> bytes(n * 4);
  auto put = [&](const char* statement, std::size_t size) {
    named(db, statement).bind(1, run).bind(2, mesh).bind_blob(3, size == 0 ? static_cast<const void*>(&none) : bytes.data(), size).run();
  };
  if (keys) {
    std::size_t i = 0;
    for (const std::vector<RelevantRank>* e : scales)
      for (const RelevantRank& r : *e) std::memcpy(bytes.data() + 4 * i++, &r.key, 4);
    put("put_run_mate_keys", 4 * n);
  }
  std::size_t i = 0;
  for (const std::vector<RelevantRank>* e : scales)
    for (const RelevantRank& r : *e) {
      if (width == 2) {
        const std::uint16_t v = std::uint16_t(r.rank);
        std::memcpy(bytes.data() + 2 * i, &v, 2);
      } else {
        std::memcpy(bytes.data() + 4 * i, &r.rank, 4);
      }
      ++i;
    }
  put("put_run_ranks", width * n);
}

void delete_run_ranks(const Connection& db, std::int64_t run) {
  named(db, "delete_run_ranks").bind(1, run).run();
  named(db, "delete_run_mate_keys").bind(1, run).run();
}

std::vector<std::pair<std::int64_t, std::string>> removed_meshes(const Connection& db) {
  std::vector<std::pair<std::int64_t, std::string>> out;
  Statement s = named(db, "removed_meshes");
  while (s.step()) out.emplace_back(s.integer(0), s.text(1));
  return out;
}

void forget_removed_mesh(const Connection& db, std::int64_t removed, const std::string& removed_hash) {
  named(db, "forget_removed_profiles").bind(1, removed).bind(2, removed_hash).run();
  named(db, "forget_removed_descriptors").bind(1, removed).run();
  named(db, "forget_removed_mesh").bind(1, removed).run();
}

bool read_removed_descriptors(const Connection& db, const ParameterSetInfo& ps, std::size_t scale, std::int64_t removed,
                              std::vector<float>& out) {
  out.assign(ps.points * ps.dimension, 0.0f);
  std::vector<char> have(ps.points, 0);
  Statement s = named(db, "removed_descriptors");
  s.bind(1, removed).bind(2, ps.id).bind(3, std::int64_t(scale));
  std::size_t n = 0;
  while (s.step()) {
    const std::int64_t p = s.integer(0);
    const auto blob = s.blob(1);
    if (p < 0 || std::size_t(p) >= ps.points || have[std::size_t(p)] || blob.size() != ps.dimension * sizeof(float)) return false;
    std::memcpy(out.data() + std::size_t(p) * ps.dimension, blob.data(), blob.size());
    have[std::size_t(p)] = 1;
    ++n;
  }
  return n == ps.points;
}

std::vector<std::size_t> vertex_map_counts(const Connection& db, std::int64_t run, const RankedMeshes& meshes) {
  std::vector<std::size_t> have(meshes.size(), 0);
  Statement v = named(db, "run_map_meshes");
  v.bind(1, run);
  while (v.step()) {
    const std::size_t l = meshes.find(v.integer(0));
    if (l != SIZE_MAX) ++have[l];
  }
  return have;
}

void write_vertex_map(const Connection& db, std::int64_t run, std::int64_t mesh, std::size_t scale, std::span<const float> values) {
  named(db, "delete_vertex_map").bind(1, run).bind(2, mesh).bind(3, std::int64_t(scale)).run();
  named(db, "put_vertex_map").bind(1, run).bind(2, mesh).bind(3, std::int64_t(scale))
      .bind_blob(4, values.data(), values.size() * sizeof(float)).run();
}

}  // namespace distinct::detail
