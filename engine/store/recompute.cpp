// Recompute: distance profiles (paper Sec. 3.3) stored per pair of meshes and scale, then the
// distinction of every region (the retrieval measure of its profile's ranking) and vertex maps
// (Sec. 3.4); or, with --approx, distinction from FLANN nearest-neighbour lists instead of
// profiles. Only what is stale is computed: a profile pair is fresh while both meshes'
// content hashes match; a distinction run is fresh while its classification version, the set
// of ranked meshes and its method match. Profiles commit per chunk of meshes (a kill loses
// one chunk); a run is then updated in place, writing only the scores that changed.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <thread>
#include <unordered_map>

#include "store/ann_store.h"
#include "store/database_impl.h"
#include "util/failure.h"

namespace distinct {

using detail::fail;
using detail::Statement;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct RankedMesh {
  std::int64_t id;
  std::string hash;
  double radius_max;
};

// One recompute: its inputs (resolve), then its stages in order.
class Recompute {
 public:
  Recompute(detail::Connection& db, const RecomputeOptions& o) : db_(db), o_(o) {}

  Result<RecomputeReport> run() {
    if (!(o_.sigma > 0)) return Status(ErrorCode::invalid_argument, "sigma must be positive");
    if (o_.approximate && (o_.neighbors == 0 || o_.checks < 1))
      return Status(ErrorCode::invalid_argument, "--neighbors and --checks must be positive");
    if (Status s = resolve(); !s.ok()) return s;
    if (m_ < 2) return report_;
    const auto t_prof = Clock::now();
    if (!o_.approximate) {
      for (std::size_t scale : scale_idx_)
        if (Status s = update_profiles(scale); !s.ok()) return s;
      const std::size_t all = m_ * (m_ - 1) * scale_idx_.size();
      report_.pairs_reused = all - std::min(report_.pairs_computed, all);
    }
    report_.profile_seconds = seconds_since(t_prof);
    const auto t_score = Clock::now();
    if (run_is_fresh()) {
      report_.scores_were_fresh = true;
      return report_;
    }
    load_regions();
    std::vector<std::vector<double>> approx(scales_.size());
    for (std::size_t si = 0; o_.approximate && si < scale_idx_.size(); ++si)
      if (Status s = approximate_scores(si, approx[scale_idx_[si]]); !s.ok()) return s;
    write_run(approx);
    report_.score_seconds = seconds_since(t_score);
    return report_;
  }

 private:
  // Parameter set, classification, scales, the ranked meshes and their labels.
  Status resolve() {
    {
      Statement s = db_.prepare("SELECT id, points, dimension FROM parameter_sets ORDER BY id");
      std::size_t n = 0;
      while (s.step()) {
        ++n;
        if (o_.parameter_set == 0 || s.integer(0) == o_.parameter_set) {
          if (o_.parameter_set == 0 && n > 1)
            return Status(ErrorCode::invalid_argument, "the database has several parameter sets; choose one (see `distinct status`)");
          ps_ = s.integer(0);
          points_ = std::size_t(s.integer(1));
          dim_ = std::size_t(s.integer(2));
        }
      }
      if (points_ == 0) return Status(ErrorCode::not_found, "no such parameter set (ingest meshes first)");
      if (dim_ == 0) fail(ErrorCode::corruption, "parameter set without a descriptor dimension");
      Statement sc = db_.prepare("SELECT j.value FROM parameter_sets p, json_each(p.scales) j WHERE p.id = ?1 ORDER BY j.key");
      sc.bind(1, ps_);
      while (sc.step()) scales_.push_back(sc.real(0));
    }
    {
      Statement s = db_.prepare("SELECT id, name, version FROM classifications ORDER BY id");
      std::size_t n = 0;
      while (s.step()) {
        ++n;
        if (o_.classification.empty() || s.text(1) == o_.classification) {
          if (o_.classification.empty() && n > 1)
            return Status(ErrorCode::invalid_argument, "the database has several classifications; choose one with --classification");
          cf_ = s.integer(0);
          cf_version_ = s.integer(2);
        }
      }
      if (cf_ == 0)
        return Status(ErrorCode::not_found, o_.classification.empty() ? "the database has no classification"
                                                                      : "no classification named '" + o_.classification + "'");
    }
    if (o_.scales.empty()) {
      for (std::size_t i = 0; i < scales_.size(); ++i) scale_idx_.push_back(i);
    } else {
      for (double want : o_.scales) {
        auto it = std::find_if(scales_.begin(), scales_.end(), [&](double s) { return std::fabs(s - want) < 1e-9; });
        if (it == scales_.end()) return Status(ErrorCode::invalid_argument, "the parameter set has no scale " + std::to_string(want));
        scale_idx_.push_back(std::size_t(it - scales_.begin()));
      }
    }
    // The ranked database: meshes with fresh descriptors for this parameter set.
    {
      Statement s = db_.prepare(
          "SELECT m.id, m.content_hash, m.radius_max FROM descriptor_runs dr JOIN meshes m ON m.id = dr.mesh_id "
          "WHERE dr.parameter_set_id = ?1 AND dr.mesh_hash = m.content_hash ORDER BY m.id");
      s.bind(1, ps_);
      while (s.step()) meshes_.push_back({s.integer(0), s.text(1), s.real(2)});
    }
    m_ = meshes_.size();
    report_.meshes = m_;
    for (std::size_t i = 0; i < m_; ++i) index_[meshes_[i].id] = i;
    labels_.assign(m_, -1);
    {
      std::map<std::int64_t, int> dense;
      Statement s = db_.prepare("SELECT mesh_id, class_id FROM memberships WHERE classification_id = ?1");
      s.bind(1, cf_);
      while (s.step()) {
        auto it = index_.find(s.integer(0));
        if (it == index_.end()) continue;
        labels_[it->second] = dense.emplace(s.integer(1), int(dense.size())).first->second;
      }
    }
    // The ranked set, as the distinction_status view recomputes it in SQL.
    for (const RankedMesh& r : meshes_) fingerprint_ += (fingerprint_.empty() ? "" : ",") + std::to_string(r.id) + ":" + r.hash;
    measure_ = measure_name(o_.measure);
    method_ = o_.approximate ? "approx checks=" + std::to_string(o_.checks) + " " + o_.ann.describe() : std::string("exact");
    neighbors_ = o_.approximate ? std::int64_t(o_.neighbors) : 0;
    row_mesh_.resize(m_ * points_);
    for (std::size_t i = 0; i < row_mesh_.size(); ++i) row_mesh_[i] = std::uint32_t(i / points_);
    return {};
  }

  // The descriptors of one scale of every ranked mesh, rows grouped by mesh, into x_ / set_.
  void load_descriptors(std::size_t scale) {
    x_.resize(m_ * points_ * dim_);  // every row is filled below (or the load fails)
    Statement s = db_.prepare(
        "SELECT r.mesh_id, r.point_index, d.value FROM regions r JOIN descriptors d ON d.region_id = r.id "
        "WHERE r.parameter_set_id = ?1 AND d.scale_index = ?2");
    s.bind(1, ps_).bind(2, std::int64_t(scale));
    std::vector<char> seen(m_ * points_, 0);
    std::size_t loaded = 0;
    while (s.step()) {
      auto it = index_.find(s.integer(0));
      if (it == index_.end()) continue;
      const std::size_t p = std::size_t(s.integer(1));
      const auto blob = s.blob(2);
      if (p >= points_ || blob.size() != dim_ * sizeof(float)) fail(ErrorCode::corruption, "descriptor rows do not match their parameter set");
      const std::size_t row = it->second * points_ + p;
      if (!seen[row]) ++loaded;
      seen[row] = 1;
      std::memcpy(x_.data() + row * dim_, blob.data(), blob.size());
    }
    if (loaded != m_ * points_) fail(ErrorCode::corruption, "missing descriptors for a mesh marked fresh");
    set_.data = x_;
    set_.dimension = dim_;
    set_.mesh_offsets.resize(m_ + 1);
    for (std::size_t l = 0; l <= m_; ++l) set_.mesh_offsets[l] = l * points_;
  }

  // The meshes whose pairs to recompute at one scale: a small set touching every missing pair
  // (greedy vertex cover), so that adding k meshes to m recomputes k x m pairs, not m x m.
  std::vector<std::size_t> stale_cover(std::size_t scale, std::vector<char>& dirty) {
    const std::size_t m = m_;
    std::vector<char> fresh(m * m, 0);
    Statement s = db_.prepare("SELECT mesh_id, target_id, mesh_hash, target_hash FROM profiles WHERE parameter_set_id = ?1 AND scale_index = ?2");
    s.bind(1, ps_).bind(2, std::int64_t(scale));
    while (s.step()) {
      auto a = index_.find(s.integer(0)), b = index_.find(s.integer(1));
      if (a == index_.end() || b == index_.end()) continue;
      if (s.text(2) == meshes_[a->second].hash && s.text(3) == meshes_[b->second].hash) fresh[a->second * m + b->second] = 1;
    }
    std::vector<char> missing(m * m, 0);
    std::vector<std::size_t> uncovered(m, 0);
    for (std::size_t a = 0; a < m; ++a)
      for (std::size_t b = 0; b < m; ++b)
        if (a != b && !fresh[a * m + b] && !missing[std::min(a, b) * m + std::max(a, b)]) {
          missing[std::min(a, b) * m + std::max(a, b)] = 1;
          ++uncovered[a];
          ++uncovered[b];
        }
    dirty.assign(m, 0);
    std::vector<std::size_t> cover;
    for (;;) {
      const std::size_t pick = std::size_t(std::max_element(uncovered.begin(), uncovered.end()) - uncovered.begin());
      if (uncovered[pick] == 0) break;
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

  // Stores pair (a, b): column `col` of the rows of mesh a in `rows` (row stride `stride`).
  void store_pair(Statement& put, std::size_t scale, std::size_t a, std::size_t b, const float* rows, std::size_t stride,
                  std::size_t col) {
    column_.resize(points_);
    for (std::size_t p = 0; p < points_; ++p) column_[p] = rows[p * stride + col];
    put.reset();
    put.bind(1, ps_).bind(2, std::int64_t(scale)).bind(3, meshes_[a].id).bind(4, meshes_[b].id).bind(5, meshes_[a].hash)
        .bind(6, meshes_[b].hash).bind_blob(7, column_.data(), points_ * sizeof(float)).run();
    ++report_.pairs_computed;
  }

  // Computes and stores the stale profile pairs of one scale, chunk by chunk.
  Status update_profiles(std::size_t scale) {
    const std::size_t m = m_, points = points_;
    std::vector<char> dirty;
    const std::vector<std::size_t> d = stale_cover(scale, dirty);
    if (d.empty()) return {};
    load_descriptors(scale);
    Statement put = db_.prepare(
        "INSERT OR REPLACE INTO profiles (parameter_set_id, scale_index, mesh_id, target_id, mesh_hash, target_hash, "
        "distances) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)");
    ProfileOptions po;
    po.threads = o_.threads;
    const std::size_t chunk = std::max<std::size_t>(1, o_.chunk_meshes);
    const std::string stage = "profiles scale " + std::to_string(scales_[scale]);
    const std::size_t chunks = (d.size() + chunk - 1) / chunk;
    if (d.size() == m) {
      // From scratch: symmetric chunks (each pair of blocks once).
      std::vector<float> prof(m * points * m, 0.0f);
      for (std::size_t c = 0; c < chunks; ++c) {
        po.chunk_begin = c * chunk;
        po.chunk_end = std::min(m, (c + 1) * chunk);
        if (Status st = self_distance_profiles(set_, prof, po); !st.ok()) return st;
        detail::Transaction tx(db_);
        for (std::size_t a = po.chunk_begin; a < po.chunk_end; ++a)
          for (std::size_t b = po.chunk_begin; b < m; ++b)
            if (a != b) store_pair(put, scale, a, b, prof.data() + a * points * m, m, b);
        for (std::size_t a = po.chunk_end; a < m; ++a)
          for (std::size_t b = po.chunk_begin; b < po.chunk_end; ++b)
            store_pair(put, scale, a, b, prof.data() + a * points * m, m, b);
        tx.commit();
        if (o_.progress) o_.progress({stage, c + 1, chunks});
      }
      return {};
    }
    // Incremental: pairs of the dirty meshes with everything, chunk by chunk; both directions
    // come from one pass (the dirty rows of `back` are not needed: pairs among dirty meshes
    // are rows of their own chunk's `out`).
    std::vector<float> chunk_buf, out, back;
    for (std::size_t c = 0; c < chunks; ++c) {
      const std::vector<std::size_t> members(d.begin() + std::ptrdiff_t(c * chunk),
                                             d.begin() + std::ptrdiff_t(std::min(d.size(), (c + 1) * chunk)));
      DescriptorSet cs;
      cs.dimension = dim_;
      chunk_buf.resize(members.size() * points * dim_);
      cs.mesh_offsets = {0};
      for (std::size_t k = 0; k < members.size(); ++k) {
        std::memcpy(chunk_buf.data() + k * points * dim_, x_.data() + members[k] * points * dim_, points * dim_ * sizeof(float));
        cs.mesh_offsets.push_back((k + 1) * points);
      }
      cs.data = chunk_buf;
      out.assign(cs.rows() * m, 0.0f);
      back.assign(set_.rows() * cs.meshes(), 0.0f);
      if (Status st = cross_distance_profiles(cs, set_, out, back, po); !st.ok()) return st;
      detail::Transaction tx(db_);
      for (std::size_t k = 0; k < members.size(); ++k)
        for (std::size_t b = 0; b < m; ++b)
          if (b != members[k]) store_pair(put, scale, members[k], b, out.data() + k * points * m, m, b);
      for (std::size_t y = 0; y < m; ++y)
        if (!dirty[y])
          for (std::size_t k = 0; k < members.size(); ++k)
            store_pair(put, scale, y, members[k], back.data() + y * points * members.size(), members.size(), k);
      tx.commit();
      if (o_.progress) o_.progress({stage, c + 1, chunks});
    }
    return {};
  }

  // Nothing to do: the stored run has the same inputs and method and all its scores.
  bool run_is_fresh() {
    if (report_.pairs_computed != 0) return false;
    Statement s = db_.prepare(
        "SELECT id, classification_version, meshes_fingerprint, sigma, method, coalesce(neighbors, 0) FROM distinction_runs "
        "WHERE parameter_set_id = ?1 AND classification_id = ?2 AND measure = ?3");
    s.bind(1, ps_).bind(2, cf_).bind(3, measure_);
    if (!s.step() || s.integer(1) != cf_version_ || s.text(2) != fingerprint_ || s.real(3) != o_.sigma ||
        s.text(4) != method_ || s.integer(5) != neighbors_)
      return false;
    Statement n = db_.prepare("SELECT count(*) FROM distinctions WHERE run_id = ?1");
    n.bind(1, s.integer(0));
    n.step();
    return std::size_t(n.integer(0)) == m_ * points_ * scale_idx_.size();
  }

  // Region ids and centres in (mesh, point) order.
  void load_regions() {
    region_ids_.assign(m_ * points_, 0);
    centres_.resize(m_ * points_);
    Statement s = db_.prepare("SELECT id, mesh_id, point_index, x, y, z FROM regions WHERE parameter_set_id = ?1");
    s.bind(1, ps_);
    while (s.step()) {
      auto it = index_.find(s.integer(1));
      if (it == index_.end()) continue;
      const std::size_t row = it->second * points_ + std::size_t(s.integer(2));
      region_ids_[row] = s.integer(0);
      row_of_region_[region_ids_[row]] = row;
      centres_[row] = {float(s.real(3)), float(s.real(4)), float(s.real(5))};
    }
  }

  // Approximate distinction of one scale: each descriptor's `neighbors` nearest descriptors
  // by the scale's FLANN index, mapped to their meshes and scored block by block (memory: one
  // block of neighbour lists). The index is brought up to date and committed first, on its
  // own, so a kill keeps the indexes already built.
  Status approximate_scores(std::size_t si, std::vector<double>& out) {
    const std::size_t scale = scale_idx_[si];
    const auto t_ann = Clock::now();
    load_descriptors(scale);
    detail::Transaction itx(db_);
    detail::AnnSync sync = detail::sync_ann_index(db_, ps_, scale, o_.ann, x_, dim_, region_ids_);
    itx.commit();
    report_.ann_built += sync.built;
    report_.ann_added += sync.built ? 0 : sync.added;
    report_.ann_removed += sync.removed;
    if (sync.built) report_.ann_build_reasons.push_back(sync.why_built);
    report_.ann_index_seconds += seconds_since(t_ann);
    if (o_.progress) o_.progress({"index scale " + std::to_string(scales_[scale]), si + 1, scale_idx_.size()});
    std::vector<std::uint32_t> slot_mesh(sync.slots.size(), std::uint32_t(-1));
    for (std::size_t k = 0; k < sync.slots.size(); ++k) {
      auto it = sync.slots[k] == 0 ? row_of_region_.end() : row_of_region_.find(sync.slots[k]);
      if (it != row_of_region_.end()) slot_mesh[k] = std::uint32_t(it->second / points_);
    }
    const std::size_t rows = m_ * points_, k = o_.neighbors, block = 8192;
    out.resize(rows);
    std::vector<std::uint32_t> nb;
    std::vector<std::size_t> ids;
    std::vector<float> dists;
    const auto t_knn = Clock::now();
    for (std::size_t b = 0; b < rows; b += block) {
      const std::size_t n = std::min(block, rows - b);
      ids.resize(n * k);
      dists.resize(n * k);
      if (Status st = sync.index.knn(std::span<const float>(x_).subspan(b * dim_, n * dim_), k, o_.checks, ids, dists, o_.threads);
          !st.ok())
        return st;
      nb.resize(n * k);
      for (std::size_t j = 0; j < n * k; ++j) nb[j] = ids[j] < slot_mesh.size() ? slot_mesh[ids[j]] : std::uint32_t(-1);
      const std::vector<double> sc =
          neighbor_distinctions(nb, k, std::span(row_mesh_).subspan(b, n), labels_, o_.measure, o_.threads);
      std::copy(sc.begin(), sc.end(), out.begin() + std::ptrdiff_t(b));
      if (o_.progress) o_.progress({"search scale " + std::to_string(scales_[scale]), b / block + 1, (rows + block - 1) / block});
    }
    report_.ann_search_seconds += seconds_since(t_knn);
    return {};
  }

  // Exact distinction of one scale from the stored profiles.
  std::vector<double> exact_scores(std::size_t scale) {
    const std::size_t m = m_, points = points_;
    std::vector<float> prof(m * points * m, 0.0f);
    Statement s = db_.prepare("SELECT mesh_id, target_id, distances FROM profiles WHERE parameter_set_id = ?1 AND scale_index = ?2");
    s.bind(1, ps_).bind(2, std::int64_t(scale));
    while (s.step()) {
      auto a = index_.find(s.integer(0)), b = index_.find(s.integer(1));
      if (a == index_.end() || b == index_.end()) continue;
      const auto blob = s.blob(2);
      if (blob.size() != points * sizeof(float)) fail(ErrorCode::corruption, "profile of the wrong size");
      const float* v = reinterpret_cast<const float*>(blob.data());
      for (std::size_t p = 0; p < points; ++p) prof[(a->second * points + p) * m + b->second] = v[p];
    }
    return distinctions(prof, m, row_mesh_, labels_, o_.measure, o_.threads);
  }

  // The run row, created or updated in place; returns its id and the sigma it had.
  std::int64_t open_run(double& old_sigma) {
    std::int64_t run = 0;
    old_sigma = o_.sigma;
    {
      Statement s = db_.prepare(
          "SELECT id, sigma FROM distinction_runs WHERE parameter_set_id = ?1 AND classification_id = ?2 AND measure = ?3");
      s.bind(1, ps_).bind(2, cf_).bind(3, measure_);
      if (s.step()) {
        run = s.integer(0);
        old_sigma = s.real(1);
      }
    }
    Statement w = db_.prepare(
        run == 0 ? "INSERT INTO distinction_runs (parameter_set_id, classification_id, measure, classification_version, "
                   "meshes_fingerprint, sigma, method, neighbors) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)"
                 : "UPDATE distinction_runs SET classification_version = ?4, meshes_fingerprint = ?5, sigma = ?6, method = ?7, "
                   "neighbors = ?8, computed_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') "
                   "WHERE parameter_set_id = ?1 AND classification_id = ?2 AND measure = ?3");
    w.bind(1, ps_).bind(2, cf_).bind(3, measure_).bind(4, cf_version_).bind(5, fingerprint_).bind(6, o_.sigma).bind(7, method_);
    if (neighbors_ > 0) w.bind(8, neighbors_);
    else w.bind_null(8);
    w.run();
    if (run == 0) return db_.last_insert_rowid();
    // Scales not computed now leave the run: the run's inputs no longer describe them.
    std::string kept;
    for (std::size_t scale : scale_idx_) kept += (kept.empty() ? "" : ",") + std::to_string(scale);
    db_.exec("DELETE FROM distinctions WHERE run_id = " + std::to_string(run) + " AND scale_index NOT IN (" + kept + ")");
    db_.exec("DELETE FROM vertex_maps WHERE run_id = " + std::to_string(run) + " AND scale_index NOT IN (" + kept + ")");
    if (!o_.vertex_maps) db_.exec("DELETE FROM vertex_maps WHERE run_id = " + std::to_string(run));
    return run;
  }

  // The run's previous scores per scale (NaN for NULL, `absent` where none); rows and vertex
  // maps of regions and meshes no longer ranked are deleted.
  std::vector<std::vector<double>> previous_scores(std::int64_t run) {
    std::vector<std::vector<double>> old(scales_.size());
    for (std::size_t scale : scale_idx_) old[scale].assign(m_ * points_, kAbsent);
    std::vector<std::pair<std::int64_t, std::int64_t>> gone;
    Statement s = db_.prepare("SELECT region_id, scale_index, value FROM distinctions WHERE run_id = ?1");
    s.bind(1, run);
    while (s.step()) {
      auto it = row_of_region_.find(s.integer(0));
      if (it == row_of_region_.end()) {
        gone.emplace_back(s.integer(0), s.integer(1));
        continue;
      }
      old[std::size_t(s.integer(1))][it->second] = s.type(2) == SQLITE_NULL ? std::numeric_limits<double>::quiet_NaN() : s.real(2);
    }
    Statement del = db_.prepare("DELETE FROM distinctions WHERE run_id = ?1 AND region_id = ?2 AND scale_index = ?3");
    for (const auto& [region, scale] : gone) {
      del.reset();
      del.bind(1, run).bind(2, region).bind(3, scale).run();
    }
    std::vector<std::int64_t> unranked;
    Statement v = db_.prepare("SELECT DISTINCT mesh_id FROM vertex_maps WHERE run_id = ?1");
    v.bind(1, run);
    while (v.step())
      if (!index_.count(v.integer(0))) unranked.push_back(v.integer(0));
    Statement vdel = db_.prepare("DELETE FROM vertex_maps WHERE run_id = ?1 AND mesh_id = ?2");
    for (std::int64_t id : unranked) {
      vdel.reset();
      vdel.bind(1, run).bind(2, id).run();
    }
    return old;
  }

  // Scores every computed scale and writes the run in one transaction: only the scores that
  // changed, and the vertex maps of the meshes with a changed score (a relabel changes the
  // rankings of the classes it moves a mesh between, so it rewrites those, not the database).
  void write_run(std::vector<std::vector<double>>& approx) {
    detail::Transaction tx(db_);
    double old_sigma = 0;
    const std::int64_t run = open_run(old_sigma);
    const std::vector<std::vector<double>> old = previous_scores(run);
    Statement ins = db_.prepare("INSERT INTO distinctions (run_id, region_id, scale_index, value) VALUES (?1, ?2, ?3, ?4)");
    // An UPDATE of the value leaves the region index alone.
    Statement upd = db_.prepare("UPDATE distinctions SET value = ?4 WHERE run_id = ?1 AND region_id = ?2 AND scale_index = ?3");
    std::vector<std::vector<double>> scores(scales_.size());
    std::vector<char> changed(m_, old_sigma != o_.sigma);  // meshes whose vertex maps are out of date
    for (std::size_t si = 0; si < scale_idx_.size(); ++si) {
      const std::size_t scale = scale_idx_[si];
      scores[scale] = o_.approximate ? std::move(approx[scale]) : exact_scores(scale);
      for (std::size_t i = 0; i < scores[scale].size(); ++i) {
        const double now = scores[scale][i], before = old[scale][i];
        ++report_.scores;
        if (std::isnan(now)) ++report_.unrankable;
        if (std::isnan(now) ? std::isnan(before) : now == before) continue;
        changed[i / points_] = 1;
        Statement& st = before == kAbsent ? ins : upd;
        st.reset();
        st.bind(1, run).bind(2, region_ids_[i]).bind(3, std::int64_t(scale));
        if (std::isnan(now)) {
          st.bind_null(4);
        } else {
          st.bind(4, now);
        }
        st.run();
        ++report_.scores_written;
      }
      if (o_.progress) o_.progress({"scores", si + 1, scale_idx_.size()});
    }
    if (o_.vertex_maps) write_vertex_maps(run, scores, changed);
    tx.commit();
  }

  void write_vertex_maps(std::int64_t run, const std::vector<std::vector<double>>& scores, std::vector<char>& changed) {
    // Meshes missing a map of a computed scale need one too (first run, or maps dropped).
    {
      std::vector<std::size_t> have(m_, 0);
      Statement v = db_.prepare("SELECT mesh_id, scale_index FROM vertex_maps WHERE run_id = ?1");
      v.bind(1, run);
      while (v.step()) {
        auto it = index_.find(v.integer(0));
        if (it != index_.end()) ++have[it->second];
      }
      for (std::size_t l = 0; l < m_; ++l)
        if (have[l] != scale_idx_.size()) changed[l] = 1;
    }
    std::vector<std::size_t> todo;
    for (std::size_t l = 0; l < m_; ++l)
      if (changed[l]) todo.push_back(l);
    // Geometry is read here (one thread talks to SQLite); maps are computed on all threads.
    std::vector<Mesh> geometry(todo.size());
    {
      Statement geo = db_.prepare("SELECT vertices FROM meshes WHERE id = ?1");
      for (std::size_t k = 0; k < todo.size(); ++k) {
        geo.reset();
        geo.bind(1, meshes_[todo[k]].id);
        if (!geo.step()) fail(ErrorCode::corruption, "mesh without geometry");
        const auto blob = geo.blob(0);
        geometry[k].vertices.resize(blob.size() / sizeof(Vec3));
        std::memcpy(geometry[k].vertices.data(), blob.data(), geometry[k].vertices.size() * sizeof(Vec3));
      }
    }
    std::vector<std::vector<std::vector<float>>> maps(todo.size());  // -> scale -> vertex values
    std::atomic<std::size_t> next{0};
    auto work = [&] {
      std::vector<std::span<const double>> layers(scale_idx_.size());
      for (std::size_t k; (k = next++) < todo.size();) {
        const std::size_t l = todo[k];
        for (std::size_t si = 0; si < scale_idx_.size(); ++si)
          layers[si] = std::span<const double>(scores[scale_idx_[si]]).subspan(l * points_, points_);
        maps[k] = vertex_maps(geometry[k], std::span<const Vec3>(centres_).subspan(l * points_, points_), layers,
                              o_.sigma * meshes_[l].radius_max);
      }
    };
    std::vector<std::thread> pool;
    for (unsigned t = 1; t < std::max(1u, o_.threads); ++t) pool.emplace_back(work);
    work();
    for (auto& t : pool) t.join();
    Statement vmap = db_.prepare("INSERT OR REPLACE INTO vertex_maps (run_id, mesh_id, scale_index, vertex_values) VALUES (?1, ?2, ?3, ?4)");
    for (std::size_t k = 0; k < todo.size(); ++k)
      for (std::size_t si = 0; si < scale_idx_.size(); ++si) {
        vmap.reset();
        vmap.bind(1, run).bind(2, meshes_[todo[k]].id).bind(3, std::int64_t(scale_idx_[si]))
            .bind_blob(4, maps[k][si].data(), maps[k][si].size() * sizeof(float)).run();
        ++report_.vertex_maps_written;
      }
  }

  static constexpr double kAbsent = std::numeric_limits<double>::infinity();  // no stored score

  detail::Connection& db_;
  const RecomputeOptions& o_;
  RecomputeReport report_;
  // Inputs.
  std::int64_t ps_ = 0, cf_ = 0, cf_version_ = 0;
  std::size_t points_ = 0, dim_ = 0, m_ = 0;
  std::vector<double> scales_;
  std::vector<std::size_t> scale_idx_;           // the scales to compute
  std::vector<RankedMesh> meshes_;               // the ranked meshes, by id
  std::map<std::int64_t, std::size_t> index_;    // mesh id -> position in meshes_
  std::vector<int> labels_;                      // dense class per mesh, -1 unclassified
  std::string fingerprint_, measure_, method_;
  std::int64_t neighbors_ = 0;
  std::vector<std::uint32_t> row_mesh_;          // mesh of each (mesh, point) row
  // Working state.
  std::vector<float> x_, column_;                // descriptors of one scale; one profile column
  DescriptorSet set_;
  std::vector<std::int64_t> region_ids_;
  std::vector<Vec3> centres_;
  std::unordered_map<std::int64_t, std::size_t> row_of_region_;
};

}  // namespace

Result<RecomputeReport> Database::recompute(const RecomputeOptions& options) {
  return detail::guarded([&]() -> Result<RecomputeReport> {
    impl_->require_writable();
    detail::Connection& db = *impl_->db;
    // Recompute reads the whole profile table (and all descriptors) per scale: memory-mapped
    // reads skip a copy per page. Mapped pages are the file's page cache, counted in RSS but
    // not private memory. Reset on exit.
    if (options.memory_map) db.exec("PRAGMA mmap_size = 2147418112");
    struct Unmap {
      detail::Connection& db;
      ~Unmap() {
        try {
          db.exec("PRAGMA mmap_size = 0");
        } catch (...) {
        }
      }
    } unmap{db};
    return Recompute(db, options).run();
  });
}

}  // namespace distinct
