// Recompute: distance profiles (paper Sec. 3.3) stored per pair of meshes and scale, then the
// distinction of every region (the retrieval measure of its profile's ranking) and vertex maps
// (Sec. 3.4). Only what is stale is computed: a profile pair is fresh while both meshes'
// content hashes match; a distinction run is fresh while its classification version and the
// set of ranked meshes match. Profiles commit per chunk of meshes (a kill loses one chunk).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <set>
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

struct RankedMesh {
  std::int64_t id;
  std::string hash;
  double radius_max;
};

}  // namespace

Result<RecomputeReport> Database::recompute(const RecomputeOptions& options) {
  return detail::guarded([&]() -> Result<RecomputeReport> {
    impl_->require_writable();
    detail::Connection& db = *impl_->db;
    RecomputeReport report;
    // Recompute reads the whole profile table (and all descriptors) per scale: memory-mapped
    // reads skip a copy per page (measured: adding 1 mesh to SHREC07, 5.0 s -> 4.4 s). Mapped
    // pages are the file's page cache, counted in RSS but not private memory. Reset on exit.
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
    if (!(options.sigma > 0)) return Status(ErrorCode::invalid_argument, "sigma must be positive");

    // Which parameter set and classification.
    std::int64_t ps = options.parameter_set;
    std::size_t points = 0, dim = 0;
    std::vector<double> scales;
    {
      Statement s = db.prepare("SELECT id, points, dimension FROM parameter_sets ORDER BY id");
      std::size_t n = 0;
      while (s.step()) {
        ++n;
        if (options.parameter_set == 0 || s.integer(0) == options.parameter_set) {
          if (options.parameter_set == 0 && n > 1)
            return Status(ErrorCode::invalid_argument, "the database has several parameter sets; choose one (see `distinct status`)");
          ps = s.integer(0);
          points = std::size_t(s.integer(1));
          dim = std::size_t(s.integer(2));
        }
      }
      if (points == 0) return Status(ErrorCode::not_found, "no such parameter set (ingest meshes first)");
      if (dim == 0) fail(ErrorCode::corruption, "parameter set without a descriptor dimension");
      Statement sc = db.prepare("SELECT j.value FROM parameter_sets p, json_each(p.scales) j WHERE p.id = ?1 ORDER BY j.key");
      sc.bind(1, ps);
      while (sc.step()) scales.push_back(sc.real(0));
    }
    std::int64_t cf = 0, cf_version = 0;
    {
      Statement s = db.prepare("SELECT id, name, version FROM classifications ORDER BY id");
      std::size_t n = 0;
      while (s.step()) {
        ++n;
        if (options.classification.empty() ? true : s.text(1) == options.classification) {
          if (options.classification.empty() && n > 1)
            return Status(ErrorCode::invalid_argument, "the database has several classifications; choose one with --classification");
          cf = s.integer(0);
          cf_version = s.integer(2);
        }
      }
      if (cf == 0)
        return Status(ErrorCode::not_found, options.classification.empty() ? "the database has no classification"
                                                                           : "no classification named '" + options.classification + "'");
    }
    std::vector<std::size_t> scale_idx;
    if (options.scales.empty()) {
      for (std::size_t i = 0; i < scales.size(); ++i) scale_idx.push_back(i);
    } else {
      for (double want : options.scales) {
        auto it = std::find_if(scales.begin(), scales.end(), [&](double s) { return std::fabs(s - want) < 1e-9; });
        if (it == scales.end()) return Status(ErrorCode::invalid_argument, "the parameter set has no scale " + std::to_string(want));
        scale_idx.push_back(std::size_t(it - scales.begin()));
      }
    }

    // The ranked database: meshes with fresh descriptors for this parameter set.
    std::vector<RankedMesh> meshes;
    {
      Statement s = db.prepare(
          "SELECT m.id, m.content_hash, m.radius_max FROM descriptor_runs dr JOIN meshes m ON m.id = dr.mesh_id "
          "WHERE dr.parameter_set_id = ?1 AND dr.mesh_hash = m.content_hash ORDER BY m.id");
      s.bind(1, ps);
      while (s.step()) meshes.push_back({s.integer(0), s.text(1), s.real(2)});
    }
    const std::size_t m = meshes.size();
    report.meshes = m;
    std::map<std::int64_t, std::size_t> index;
    for (std::size_t i = 0; i < m; ++i) index[meshes[i].id] = i;
    std::vector<int> labels(m, -1);
    {
      std::map<std::int64_t, int> dense;
      Statement s = db.prepare("SELECT mesh_id, class_id FROM memberships WHERE classification_id = ?1");
      s.bind(1, cf);
      while (s.step()) {
        auto it = index.find(s.integer(0));
        if (it == index.end()) continue;
        labels[it->second] = dense.emplace(s.integer(1), int(dense.size())).first->second;
      }
    }
    // The ranked set, as the distinction_status view recomputes it in SQL.
    std::string meshes_hash;
    for (const RankedMesh& r : meshes) meshes_hash += (meshes_hash.empty() ? "" : ",") + std::to_string(r.id) + ":" + r.hash;
    if (m < 2) return report;

    // Profiles, per scale.
    const auto t_prof = Clock::now();
    std::vector<float> x;           // descriptors of one scale, rows grouped by mesh
    std::vector<float> prof;        // rows x m
    DescriptorSet set;
    auto load_descriptors = [&](std::size_t scale) {
      x.resize(m * points * dim);  // every row is filled below (or the load fails)
      Statement s = db.prepare(
          "SELECT r.mesh_id, r.point_index, d.value FROM regions r JOIN descriptors d ON d.region_id = r.id "
          "WHERE r.parameter_set_id = ?1 AND d.scale_index = ?2");
      s.bind(1, ps).bind(2, std::int64_t(scale));
      std::vector<char> seen(m * points, 0);
      std::size_t loaded = 0;
      while (s.step()) {
        auto it = index.find(s.integer(0));
        if (it == index.end()) continue;
        const std::size_t p = std::size_t(s.integer(1));
        const auto blob = s.blob(2);
        if (p >= points || blob.size() != dim * sizeof(float)) fail(ErrorCode::corruption, "descriptor rows do not match their parameter set");
        const std::size_t row = it->second * points + p;
        if (!seen[row]) ++loaded;
        seen[row] = 1;
        std::memcpy(x.data() + row * dim, blob.data(), blob.size());
      }
      if (loaded != m * points) fail(ErrorCode::corruption, "missing descriptors for a mesh marked fresh");
      set.data = x;
      set.dimension = dim;
      set.mesh_offsets.resize(m + 1);
      for (std::size_t l = 0; l <= m; ++l) set.mesh_offsets[l] = l * points;
    };
    Statement put = db.prepare(
        "INSERT OR REPLACE INTO profiles (parameter_set_id, scale_index, mesh_id, target_id, mesh_hash, target_hash, "
        "distances) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)");
    std::vector<float> column(points);
    // Stores pair (a, b) from rows of mesh a in `rows` (row stride `stride`), column `col`.
    auto store_pair = [&](std::size_t scale, std::size_t a, std::size_t b, const float* rows, std::size_t stride,
                          std::size_t col) {
      for (std::size_t p = 0; p < points; ++p) column[p] = rows[p * stride + col];
      put.reset();
      put.bind(1, ps).bind(2, std::int64_t(scale)).bind(3, meshes[a].id).bind(4, meshes[b].id).bind(5, meshes[a].hash)
          .bind(6, meshes[b].hash).bind_blob(7, column.data(), points * sizeof(float)).run();
      ++report.pairs_computed;
    };
    ProfileOptions po;
    po.threads = options.threads;
    const std::size_t chunk = std::max<std::size_t>(1, options.chunk_meshes);
    for (std::size_t scale : scale_idx) {
      if (options.approximate) break;  // ranks by nearest neighbours: no profiles
      std::vector<char> fresh(m * m, 0);
      {
        Statement s = db.prepare("SELECT mesh_id, target_id, mesh_hash, target_hash FROM profiles WHERE parameter_set_id = ?1 AND scale_index = ?2");
        s.bind(1, ps).bind(2, std::int64_t(scale));
        while (s.step()) {
          auto a = index.find(s.integer(0)), b = index.find(s.integer(1));
          if (a == index.end() || b == index.end()) continue;
          if (s.text(2) == meshes[a->second].hash && s.text(3) == meshes[b->second].hash) fresh[a->second * m + b->second] = 1;
        }
      }
      // The meshes to recompute: a small set D touching every missing pair (greedy vertex
      // cover), so that adding k meshes to m recomputes k x m pairs, not m x m.
      std::vector<char> missing(m * m, 0), dirty(m, 0);
      std::vector<std::size_t> uncovered(m, 0);
      for (std::size_t a = 0; a < m; ++a)
        for (std::size_t b = 0; b < m; ++b)
          if (a != b && !fresh[a * m + b] && !missing[std::min(a, b) * m + std::max(a, b)]) {
            missing[std::min(a, b) * m + std::max(a, b)] = 1;
            ++uncovered[a];
            ++uncovered[b];
          }
      std::vector<std::size_t> d;
      for (;;) {
        const std::size_t pick = std::size_t(std::max_element(uncovered.begin(), uncovered.end()) - uncovered.begin());
        if (uncovered[pick] == 0) break;
        dirty[pick] = 1;
        d.push_back(pick);
        for (std::size_t b = 0; b < m; ++b) {
          char& pair = missing[std::min(pick, b) * m + std::max(pick, b)];
          if (b != pick && pair) {
            pair = 0;
            --uncovered[b];
          }
        }
        uncovered[pick] = 0;
      }
      std::sort(d.begin(), d.end());
      if (d.empty()) continue;
      load_descriptors(scale);
      const std::string stage = "profiles scale " + std::to_string(scales[scale]);
      const std::size_t chunks = (d.size() + chunk - 1) / chunk;
      if (d.size() == m) {
        // From scratch: symmetric chunks (each pair of blocks once).
        prof.assign(m * points * m, 0.0f);
        for (std::size_t c = 0; c < chunks; ++c) {
          po.chunk_begin = c * chunk;
          po.chunk_end = std::min(m, (c + 1) * chunk);
          if (Status st = self_distance_profiles(set, prof, po); !st.ok()) return st;
          detail::Transaction tx(db);
          for (std::size_t a = po.chunk_begin; a < po.chunk_end; ++a)
            for (std::size_t b = po.chunk_begin; b < m; ++b)
              if (a != b) store_pair(scale, a, b, prof.data() + a * points * m, m, b);
          for (std::size_t a = po.chunk_end; a < m; ++a)
            for (std::size_t b = po.chunk_begin; b < po.chunk_end; ++b) store_pair(scale, a, b, prof.data() + a * points * m, m, b);
          tx.commit();
          if (options.progress) options.progress({stage, c + 1, chunks});
        }
      } else {
        // Incremental: pairs of the dirty meshes with everything, chunk by chunk; both
        // directions come from one pass (the dirty rows of `back` are not needed: pairs among
        // dirty meshes are rows of their own chunk's `out`).
        auto subset = [&](const std::vector<std::size_t>& which, std::vector<float>& buf) {
          DescriptorSet s;
          s.dimension = set.dimension;
          buf.resize(which.size() * points * set.dimension);
          s.mesh_offsets = {0};
          for (std::size_t k = 0; k < which.size(); ++k) {
            std::memcpy(buf.data() + k * points * set.dimension, x.data() + which[k] * points * set.dimension,
                        points * set.dimension * sizeof(float));
            s.mesh_offsets.push_back((k + 1) * points);
          }
          s.data = buf;
          return s;
        };
        std::vector<float> chunk_buf, out, back;
        for (std::size_t c = 0; c < chunks; ++c) {
          const std::vector<std::size_t> members(d.begin() + std::ptrdiff_t(c * chunk),
                                                 d.begin() + std::ptrdiff_t(std::min(d.size(), (c + 1) * chunk)));
          const DescriptorSet cs = subset(members, chunk_buf);
          out.assign(cs.rows() * m, 0.0f);
          back.assign(set.rows() * cs.meshes(), 0.0f);
          if (Status st = cross_distance_profiles(cs, set, out, back, po); !st.ok()) return st;
          detail::Transaction tx(db);
          for (std::size_t k = 0; k < members.size(); ++k)
            for (std::size_t b = 0; b < m; ++b)
              if (b != members[k]) store_pair(scale, members[k], b, out.data() + k * points * m, m, b);
          for (std::size_t y = 0; y < m; ++y)
            if (!dirty[y])
              for (std::size_t k = 0; k < members.size(); ++k)
                store_pair(scale, y, members[k], back.data() + y * points * members.size(), members.size(), k);
          tx.commit();
          if (options.progress) options.progress({stage, c + 1, chunks});
        }
      }
    }
    if (!options.approximate)
      report.pairs_reused = m * (m - 1) * scale_idx.size() - std::min(report.pairs_computed, m * (m - 1) * scale_idx.size());
    report.profile_seconds = std::chrono::duration<double>(Clock::now() - t_prof).count();

    // Distinctions and vertex maps: fresh unless an input changed.
    const auto t_score = Clock::now();
    const std::string measure = measure_name(options.measure);
    // How the meshes are ranked: every stored profile, or nearest neighbours found by FLANN
    // with these search and index parameters.
    const std::string method = options.approximate ? "approx checks=" + std::to_string(options.checks) + " " + options.ann.describe()
                                                   : std::string("exact");
    const std::int64_t neighbors = options.approximate ? std::int64_t(options.neighbors) : 0;
    if (options.approximate && (options.neighbors == 0 || options.checks < 1))
      return Status(ErrorCode::invalid_argument, "--neighbors and --checks must be positive");
    {
      Statement s = db.prepare(
          "SELECT classification_version, meshes_fingerprint, sigma, method, coalesce(neighbors, 0) FROM distinction_runs "
          "WHERE parameter_set_id = ?1 AND classification_id = ?2 AND measure = ?3");
      s.bind(1, ps).bind(2, cf).bind(3, measure);
      if (s.step() && s.integer(0) == cf_version && s.text(1) == meshes_hash && s.real(2) == options.sigma &&
          s.text(3) == method && s.integer(4) == neighbors && report.pairs_computed == 0) {
        Statement n = db.prepare("SELECT count(*) FROM distinctions d JOIN distinction_runs r ON r.id = d.run_id WHERE "
                                 "r.parameter_set_id = ?1 AND r.classification_id = ?2 AND r.measure = ?3");
        n.bind(1, ps).bind(2, cf).bind(3, measure);
        n.step();
        if (std::size_t(n.integer(0)) == m * points * scale_idx.size()) {
          report.scores_were_fresh = true;
          return report;
        }
      }
    }
    // The meshes' regions: ids and centres in (mesh, point) order.
    std::vector<std::int64_t> region_ids(m * points, 0);
    std::vector<Vec3> centres(m * points);
    std::unordered_map<std::int64_t, std::size_t> row_of_region;
    {
      Statement s = db.prepare("SELECT id, mesh_id, point_index, x, y, z FROM regions WHERE parameter_set_id = ?1");
      s.bind(1, ps);
      while (s.step()) {
        auto it = index.find(s.integer(1));
        if (it == index.end()) continue;
        const std::size_t row = it->second * points + std::size_t(s.integer(2));
        region_ids[row] = s.integer(0);
        row_of_region[region_ids[row]] = row;
        centres[row] = {float(s.real(3)), float(s.real(4)), float(s.real(5))};
      }
    }
    std::vector<std::uint32_t> row_mesh(m * points);
    for (std::size_t i = 0; i < row_mesh.size(); ++i) row_mesh[i] = std::uint32_t(i / points);
    // Approximate: each descriptor's `neighbors` nearest descriptors by its scale's FLANN
    // index, mapped to their meshes, scored block by block (memory: a block of neighbour
    // lists). Each index is brought up to date and committed on its own first, so a kill
    // keeps the indexes already built.
    std::vector<std::vector<double>> approx_scores(scales.size());
    for (std::size_t si = 0; options.approximate && si < scale_idx.size(); ++si) {
      const std::size_t scale = scale_idx[si];
      const auto t_ann = Clock::now();
      load_descriptors(scale);
      detail::Transaction itx(db);
      detail::AnnSync sync = detail::sync_ann_index(db, ps, scale, options.ann, x, dim, region_ids);
      itx.commit();
      report.ann_built += sync.built;
      report.ann_added += sync.built ? 0 : sync.added;
      report.ann_removed += sync.removed;
      if (sync.built) report.ann_build_reasons.push_back(sync.why_built);
      report.ann_index_seconds += std::chrono::duration<double>(Clock::now() - t_ann).count();
      if (options.progress) options.progress({"index scale " + std::to_string(scales[scale]), si + 1, scale_idx.size()});
      std::vector<std::uint32_t> slot_mesh(sync.slots.size(), std::uint32_t(-1));
      for (std::size_t k = 0; k < sync.slots.size(); ++k) {
        auto it = sync.slots[k] == 0 ? row_of_region.end() : row_of_region.find(sync.slots[k]);
        if (it != row_of_region.end()) slot_mesh[k] = std::uint32_t(it->second / points);
      }
      const std::size_t rows = m * points, kk = options.neighbors, block = 8192;
      std::vector<std::uint32_t> nb;
      approx_scores[scale].resize(rows);
      std::vector<std::size_t> ids;
      std::vector<float> dists;
      const auto t_knn = Clock::now();
      for (std::size_t b = 0; b < rows; b += block) {
        const std::size_t n = std::min(block, rows - b);
        ids.resize(n * kk);
        dists.resize(n * kk);
        if (Status st = sync.index.knn(std::span<const float>(x).subspan(b * dim, n * dim), kk, options.checks, ids, dists,
                                       options.threads);
            !st.ok())
          return st;
        nb.resize(n * kk);
        for (std::size_t j = 0; j < n * kk; ++j) nb[j] = ids[j] < slot_mesh.size() ? slot_mesh[ids[j]] : std::uint32_t(-1);
        const std::vector<double> sc = neighbor_distinctions(nb, kk, std::span(row_mesh).subspan(b, n), labels, options.measure,
                                                             options.threads);
        std::copy(sc.begin(), sc.end(), approx_scores[scale].begin() + std::ptrdiff_t(b));
        if (options.progress) options.progress({"search scale " + std::to_string(scales[scale]), b / block + 1, (rows + block - 1) / block});
      }
      report.ann_search_seconds += std::chrono::duration<double>(Clock::now() - t_knn).count();
    }
    // The run is updated in place: only scores that changed are written, and only the vertex
    // maps of meshes with a changed score are recomputed. A relabel changes the rankings of
    // the classes it moves a mesh between, so it rewrites those, not the whole database.
    detail::Transaction tx(db);
    std::int64_t run = 0;
    double old_sigma = options.sigma;
    {
      Statement s = db.prepare(
          "SELECT id, sigma FROM distinction_runs WHERE parameter_set_id = ?1 AND classification_id = ?2 AND measure = ?3");
      s.bind(1, ps).bind(2, cf).bind(3, measure);
      if (s.step()) {
        run = s.integer(0);
        old_sigma = s.real(1);
      }
    }
    if (run == 0) {
      Statement ins_run = db.prepare(
          "INSERT INTO distinction_runs (parameter_set_id, classification_id, measure, classification_version, "
          "meshes_fingerprint, sigma, method, neighbors) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)");
      ins_run.bind(1, ps).bind(2, cf).bind(3, measure).bind(4, cf_version).bind(5, meshes_hash).bind(6, options.sigma).bind(7, method);
      if (neighbors > 0) ins_run.bind(8, neighbors);
      else ins_run.bind_null(8);
      ins_run.run();
      run = db.last_insert_rowid();
    } else {
      Statement up = db.prepare(
          "UPDATE distinction_runs SET classification_version = ?2, meshes_fingerprint = ?3, sigma = ?4, method = ?5, "
          "neighbors = ?6, computed_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') WHERE id = ?1");
      up.bind(1, run).bind(2, cf_version).bind(3, meshes_hash).bind(4, options.sigma).bind(5, method);
      if (neighbors > 0) up.bind(6, neighbors);
      else up.bind_null(6);
      up.run();
      // Scales not computed now leave the run: the run's inputs no longer describe them.
      std::string kept;
      for (std::size_t scale : scale_idx) kept += (kept.empty() ? "" : ",") + std::to_string(scale);
      db.exec("DELETE FROM distinctions WHERE run_id = " + std::to_string(run) + " AND scale_index NOT IN (" + kept + ")");
      db.exec("DELETE FROM vertex_maps WHERE run_id = " + std::to_string(run) + " AND scale_index NOT IN (" + kept + ")");
      if (!options.vertex_maps) db.exec("DELETE FROM vertex_maps WHERE run_id = " + std::to_string(run));
    }
    // The run's previous scores (NaN for NULL); rows of regions no longer ranked are deleted.
    constexpr double absent = std::numeric_limits<double>::infinity();
    std::vector<std::vector<double>> old(scales.size());
    for (std::size_t scale : scale_idx) old[scale].assign(m * points, absent);
    {
      std::vector<std::pair<std::int64_t, std::int64_t>> gone;
      Statement s = db.prepare("SELECT region_id, scale_index, value FROM distinctions WHERE run_id = ?1");
      s.bind(1, run);
      while (s.step()) {
        auto it = row_of_region.find(s.integer(0));
        if (it == row_of_region.end()) {
          gone.emplace_back(s.integer(0), s.integer(1));
          continue;
        }
        old[std::size_t(s.integer(1))][it->second] =
            s.type(2) == SQLITE_NULL ? std::numeric_limits<double>::quiet_NaN() : s.real(2);
      }
      Statement del = db.prepare("DELETE FROM distinctions WHERE run_id = ?1 AND region_id = ?2 AND scale_index = ?3");
      for (const auto& [region, scale] : gone) {
        del.reset();
        del.bind(1, run).bind(2, region).bind(3, scale).run();
      }
      std::vector<std::int64_t> unranked;
      Statement v = db.prepare("SELECT DISTINCT mesh_id FROM vertex_maps WHERE run_id = ?1");
      v.bind(1, run);
      while (v.step())
        if (!index.count(v.integer(0))) unranked.push_back(v.integer(0));
      Statement vdel = db.prepare("DELETE FROM vertex_maps WHERE run_id = ?1 AND mesh_id = ?2");
      for (std::int64_t id : unranked) {
        vdel.reset();
        vdel.bind(1, run).bind(2, id).run();
      }
    }
    Statement ins = db.prepare("INSERT INTO distinctions (run_id, region_id, scale_index, value) VALUES (?1, ?2, ?3, ?4)");
    Statement upd = db.prepare("UPDATE distinctions SET value = ?4 WHERE run_id = ?1 AND region_id = ?2 AND scale_index = ?3");
    Statement vmap = db.prepare("INSERT OR REPLACE INTO vertex_maps (run_id, mesh_id, scale_index, vertex_values) VALUES (?1, ?2, ?3, ?4)");
    std::vector<std::vector<double>> scores(scales.size());
    std::vector<char> changed(m, old_sigma != options.sigma);  // meshes whose vertex maps are out of date
    for (std::size_t si = 0; si < scale_idx.size(); ++si) {
      const std::size_t scale = scale_idx[si];
      if (!options.approximate) {
        prof.assign(m * points * m, 0.0f);
        Statement s = db.prepare("SELECT mesh_id, target_id, distances FROM profiles WHERE parameter_set_id = ?1 AND scale_index = ?2");
        s.bind(1, ps).bind(2, std::int64_t(scale));
        while (s.step()) {
          auto a = index.find(s.integer(0)), b = index.find(s.integer(1));
          if (a == index.end() || b == index.end()) continue;
          const auto blob = s.blob(2);
          if (blob.size() != points * sizeof(float)) fail(ErrorCode::corruption, "profile of the wrong size");
          const float* v = reinterpret_cast<const float*>(blob.data());
          for (std::size_t p = 0; p < points; ++p) prof[(a->second * points + p) * m + b->second] = v[p];
        }
        scores[scale] = distinctions(prof, m, row_mesh, labels, options.measure, options.threads);
      } else {
        scores[scale] = std::move(approx_scores[scale]);
      }
      for (std::size_t i = 0; i < scores[scale].size(); ++i) {
        const double now = scores[scale][i], before = old[scale][i];
        ++report.scores;
        if (std::isnan(now)) ++report.unrankable;
        if (std::isnan(now) ? std::isnan(before) : now == before) continue;
        changed[i / points] = 1;
        // An UPDATE of the value leaves the region index alone; new rows are inserted.
        Statement& st = before == absent ? ins : upd;
        st.reset();
        st.bind(1, run).bind(2, region_ids[i]).bind(3, std::int64_t(scale));
        if (std::isnan(now)) {
          st.bind_null(4);
        } else {
          st.bind(4, now);
        }
        st.run();
        ++report.scores_written;
      }
      if (options.progress) options.progress({"scores", si + 1, scale_idx.size()});
    }
    if (options.vertex_maps) {
      // Meshes missing a map of a computed scale need one too (first run, or maps dropped).
      {
        std::vector<std::size_t> have(m, 0);
        Statement v = db.prepare("SELECT mesh_id, scale_index FROM vertex_maps WHERE run_id = ?1");
        v.bind(1, run);
        while (v.step()) {
          auto it = index.find(v.integer(0));
          if (it != index.end()) ++have[it->second];
        }
        for (std::size_t l = 0; l < m; ++l)
          if (have[l] != scale_idx.size()) changed[l] = 1;
      }
      std::vector<std::size_t> todo;
      for (std::size_t l = 0; l < m; ++l)
        if (changed[l]) todo.push_back(l);
      // Geometry is read here (one thread talks to SQLite); maps are computed on all threads.
      std::vector<Mesh> geometry(todo.size());
      Statement geo = db.prepare("SELECT vertices FROM meshes WHERE id = ?1");
      for (std::size_t k = 0; k < todo.size(); ++k) {
        geo.reset();
        geo.bind(1, meshes[todo[k]].id);
        if (!geo.step()) fail(ErrorCode::corruption, "mesh without geometry");
        const auto blob = geo.blob(0);
        geometry[k].vertices.resize(blob.size() / sizeof(Vec3));
        std::memcpy(geometry[k].vertices.data(), blob.data(), geometry[k].vertices.size() * sizeof(Vec3));
      }
      geo.reset();
      std::vector<std::vector<std::vector<float>>> maps(todo.size());  // -> scale -> vertex values
      std::atomic<std::size_t> next{0};
      auto work = [&] {
        std::vector<std::span<const double>> layers(scale_idx.size());
        for (std::size_t k; (k = next++) < todo.size();) {
          const std::size_t l = todo[k];
          for (std::size_t si = 0; si < scale_idx.size(); ++si)
            layers[si] = std::span<const double>(scores[scale_idx[si]]).subspan(l * points, points);
          maps[k] = vertex_maps(geometry[k], std::span(centres).subspan(l * points, points), layers,
                                options.sigma * meshes[l].radius_max);
        }
      };
      std::vector<std::thread> pool;
      for (unsigned t = 1; t < std::max(1u, options.threads); ++t) pool.emplace_back(work);
      work();
      for (auto& t : pool) t.join();
      for (std::size_t k = 0; k < todo.size(); ++k)
        for (std::size_t si = 0; si < scale_idx.size(); ++si) {
          vmap.reset();
          vmap.bind(1, run).bind(2, meshes[todo[k]].id).bind(3, std::int64_t(scale_idx[si]))
              .bind_blob(4, maps[k][si].data(), maps[k][si].size() * sizeof(float)).run();
          ++report.vertex_maps_written;
        }
    }
    tx.commit();
    report.score_seconds = std::chrono::duration<double>(Clock::now() - t_score).count();
    return report;
  });
}

}  // namespace distinct
