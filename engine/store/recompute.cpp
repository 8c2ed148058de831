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
    if (!(options.sigma > 0)) return Status(ErrorCode::invalid_argument, "sigma must be positive");

    // Which parameter set and classification.
    std::int64_t ps = options.parameter_set;
    std::size_t points = 0;
    std::vector<double> scales;
    {
      Statement s = db.prepare("SELECT id, points FROM parameter_sets ORDER BY id");
      std::size_t n = 0;
      while (s.step()) {
        ++n;
        if (options.parameter_set == 0 || s.integer(0) == options.parameter_set) {
          if (options.parameter_set == 0 && n > 1)
            return Status(ErrorCode::invalid_argument, "the database has several parameter sets; choose one (see `distinct status`)");
          ps = s.integer(0);
          points = std::size_t(s.integer(1));
        }
      }
      if (points == 0) return Status(ErrorCode::not_found, "no such parameter set (ingest meshes first)");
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
      x.assign(m * points * 512, 0.0f);
      std::size_t dim = 0;
      Statement s = db.prepare(
          "SELECT r.mesh_id, r.point_index, d.value FROM regions r JOIN descriptors d ON d.region_id = r.id "
          "WHERE r.parameter_set_id = ?1 AND d.scale_index = ?2");
      s.bind(1, ps).bind(2, std::int64_t(scale));
      std::size_t loaded = 0;
      while (s.step()) {
        auto it = index.find(s.integer(0));
        if (it == index.end()) continue;
        const std::size_t p = std::size_t(s.integer(1));
        const auto blob = s.blob(2);
        if (dim == 0) {
          dim = blob.size() / sizeof(float);
          x.assign(m * points * dim, 0.0f);
        }
        if (p >= points || blob.size() != dim * sizeof(float)) fail(ErrorCode::corruption, "descriptor rows do not match their parameter set");
        std::memcpy(x.data() + (it->second * points + p) * dim, blob.data(), blob.size());
        ++loaded;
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
        // Incremental: pairs of the dirty meshes with everything, chunk by chunk.
        std::vector<std::size_t> clean;
        for (std::size_t a = 0; a < m; ++a)
          if (!dirty[a]) clean.push_back(a);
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
        std::vector<float> clean_buf, chunk_buf, out1, out2;
        const DescriptorSet clean_set = subset(clean, clean_buf);
        for (std::size_t c = 0; c < chunks; ++c) {
          const std::vector<std::size_t> members(d.begin() + std::ptrdiff_t(c * chunk),
                                                 d.begin() + std::ptrdiff_t(std::min(d.size(), (c + 1) * chunk)));
          const DescriptorSet cs = subset(members, chunk_buf);
          out1.assign(cs.rows() * m, 0.0f);
          if (Status st = distance_profiles(cs, set, out1, po); !st.ok()) return st;
          if (!clean.empty()) {
            out2.assign(clean_set.rows() * cs.meshes(), 0.0f);
            if (Status st = distance_profiles(clean_set, cs, out2, po); !st.ok()) return st;
          }
          detail::Transaction tx(db);
          for (std::size_t k = 0; k < members.size(); ++k)
            for (std::size_t b = 0; b < m; ++b)
              if (b != members[k]) store_pair(scale, members[k], b, out1.data() + k * points * m, m, b);
          for (std::size_t y = 0; y < clean.size(); ++y)
            for (std::size_t k = 0; k < members.size(); ++k)
              store_pair(scale, clean[y], members[k], out2.data() + y * points * members.size(), members.size(), k);
          tx.commit();
          if (options.progress) options.progress({stage, c + 1, chunks});
        }
      }
    }
    report.pairs_reused = m * (m - 1) * scale_idx.size() - std::min(report.pairs_computed, m * (m - 1) * scale_idx.size());
    report.profile_seconds = std::chrono::duration<double>(Clock::now() - t_prof).count();

    // Distinctions and vertex maps: fresh unless an input changed.
    const auto t_score = Clock::now();
    const std::string measure = measure_name(options.measure);
    {
      Statement s = db.prepare(
          "SELECT classification_version, meshes_fingerprint, sigma FROM distinction_runs WHERE parameter_set_id = ?1 AND "
          "classification_id = ?2 AND measure = ?3");
      s.bind(1, ps).bind(2, cf).bind(3, measure);
      if (s.step() && s.integer(0) == cf_version && s.text(1) == meshes_hash && s.real(2) == options.sigma &&
          report.pairs_computed == 0) {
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
    detail::Transaction tx(db);
    db.prepare("DELETE FROM distinction_runs WHERE parameter_set_id = ?1 AND classification_id = ?2 AND measure = ?3")
        .bind(1, ps).bind(2, cf).bind(3, measure).run();
    db.prepare("INSERT INTO distinction_runs (parameter_set_id, classification_id, measure, classification_version, "
               "meshes_fingerprint, sigma) VALUES (?1, ?2, ?3, ?4, ?5, ?6)")
        .bind(1, ps).bind(2, cf).bind(3, measure).bind(4, cf_version).bind(5, meshes_hash).bind(6, options.sigma).run();
    const std::int64_t run = db.last_insert_rowid();
    // Region ids and centres in (mesh, point) order.
    std::vector<std::int64_t> region_ids(m * points, 0);
    std::vector<Vec3> centres(m * points);
    {
      Statement s = db.prepare("SELECT id, mesh_id, point_index, x, y, z FROM regions WHERE parameter_set_id = ?1");
      s.bind(1, ps);
      while (s.step()) {
        auto it = index.find(s.integer(1));
        if (it == index.end()) continue;
        const std::size_t row = it->second * points + std::size_t(s.integer(2));
        region_ids[row] = s.integer(0);
        centres[row] = {float(s.real(3)), float(s.real(4)), float(s.real(5))};
      }
    }
    std::vector<std::uint32_t> row_mesh(m * points);
    for (std::size_t i = 0; i < row_mesh.size(); ++i) row_mesh[i] = std::uint32_t(i / points);
    Statement ins = db.prepare("INSERT INTO distinctions (run_id, region_id, scale_index, value) VALUES (?1, ?2, ?3, ?4)");
    Statement vmap = db.prepare("INSERT INTO vertex_maps (run_id, mesh_id, scale_index, vertex_values) VALUES (?1, ?2, ?3, ?4)");
    std::vector<std::vector<double>> scores(scales.size());
    for (std::size_t si = 0; si < scale_idx.size(); ++si) {
      const std::size_t scale = scale_idx[si];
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
      for (std::size_t i = 0; i < scores[scale].size(); ++i) {
        ins.reset();
        ins.bind(1, run).bind(2, region_ids[i]).bind(3, std::int64_t(scale));
        if (std::isnan(scores[scale][i])) {
          ins.bind_null(4);
          ++report.unrankable;
        } else {
          ins.bind(4, scores[scale][i]);
        }
        ins.run();
        ++report.scores;
      }
      if (options.progress) options.progress({"scores", si + 1, scale_idx.size()});
    }
    if (options.vertex_maps) {
      // Geometry is read here (one thread talks to SQLite); maps are computed on all threads.
      std::vector<Mesh> geometry(m);
      Statement geo = db.prepare("SELECT vertices FROM meshes WHERE id = ?1");
      for (std::size_t l = 0; l < m; ++l) {
        geo.reset();
        geo.bind(1, meshes[l].id);
        if (!geo.step()) fail(ErrorCode::corruption, "mesh without geometry");
        const auto blob = geo.blob(0);
        geometry[l].vertices.resize(blob.size() / sizeof(Vec3));
        std::memcpy(geometry[l].vertices.data(), blob.data(), geometry[l].vertices.size() * sizeof(Vec3));
      }
      geo.reset();
      std::vector<std::vector<float>> maps(m * scale_idx.size());
      std::atomic<std::size_t> next{0};
      auto work = [&] {
        for (std::size_t job; (job = next++) < maps.size();) {
          const std::size_t l = job / scale_idx.size(), scale = scale_idx[job % scale_idx.size()];
          maps[job] = vertex_map(geometry[l], std::span(centres).subspan(l * points, points),
                                 std::span(scores[scale]).subspan(l * points, points), options.sigma * meshes[l].radius_max);
        }
      };
      std::vector<std::thread> pool;
      for (unsigned t = 1; t < std::max(1u, options.threads); ++t) pool.emplace_back(work);
      work();
      for (auto& t : pool) t.join();
      for (std::size_t job = 0; job < maps.size(); ++job) {
        vmap.reset();
        vmap.bind(1, run).bind(2, meshes[job / scale_idx.size()].id).bind(3, std::int64_t(scale_idx[job % scale_idx.size()]))
            .bind_blob(4, maps[job].data(), maps[job].size() * sizeof(float)).run();
      }
    }
    tx.commit();
    report.score_seconds = std::chrono::duration<double>(Clock::now() - t_score).count();
    return report;
  });
}

}  // namespace distinct
