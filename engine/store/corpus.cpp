// Reading a retrieval corpus from the store and keeping per-mesh retrieval data (store/corpus.h).
#include "store/corpus.h"

#include <algorithm>
#include <cstring>
#include <limits>
#include <map>
#include <unordered_map>

#include "descriptor/parameters.h"
#include "distinct/retrieval.h"
#include "store/schema.h"
#include "util/failure.h"
#include "util/parallel.h"

namespace distinct::detail {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The learned map a parameter set's parameters name ("projection":"<id>"), from the
// projections table (its numbers: the provenance is Database::projection_use's); none when
// they name none.
std::shared_ptr<const Projection> stored_projection(const detail::Connection& db, const std::string& json) {
  const std::optional<std::string> named = named_projection(json);
  if (!named) return nullptr;
  if (named->empty()) fail(ErrorCode::corruption, "parameter set's projection id is not closed: " + json);
  const std::string& id = *named;
  Statement s = db.prepare(detail::statement("projection_by_id"));
  s.bind(1, id);
  if (!s.step()) fail(ErrorCode::corruption, "the parameter set's projection " + id + " is not in table projections");
  auto p = std::make_shared<Projection>();
  p->input = std::size_t(s.integer(0));
  p->output = std::size_t(s.integer(1));
  const std::span<const std::uint8_t> blob = s.blob(2);
  if (blob.size() != p->input * p->output * sizeof(float))
    fail(ErrorCode::corruption, "projection " + id + " has " + std::to_string(blob.size()) + " bytes, not " +
                                    std::to_string(p->input * p->output * sizeof(float)));
  p->matrix.resize(p->input * p->output);
  std::memcpy(p->matrix.data(), blob.data(), blob.size());
  if (p->id() != id) fail(ErrorCode::corruption, "projection " + id + " does not hash to its id");
  return p;
}

// The HSD options of a parameter set, from its canonical parameters (kind "hsd").
HsdOptions hsd_options(const detail::Connection& db, const std::string& kind, const std::string& json) {
  if (kind != "hsd") fail(ErrorCode::not_supported, "descriptor kind '" + kind + "' has no centroid or query support");
  auto number = [&](const char* key) -> double {
    const std::string k = std::string("\"") + key + "\":";
    const std::size_t at = json.find(k);
    if (at == std::string::npos) fail(ErrorCode::corruption, "parameter set lacks '" + std::string(key) + "'");
    const std::string rest = json.substr(at + k.size());
    if (rest.rfind("true", 0) == 0) return 1;
    if (rest.rfind("false", 0) == 0) return 0;
    return std::strtod(rest.c_str(), nullptr);
  };
  HsdOptions o;
  o.shells = int(number("shells"));
  o.frequencies = int(number("frequencies"));
  o.angular_bandwidth = int(number("angular_bandwidth"));
  o.truncation = int(number("truncation"));
  o.normalize = number("normalize") != 0;
  const double sigma = number("sigma");
  // The canonical text rounds sigma; keep the exact default when it is that value.
  if (std::abs(sigma - o.sigma) > 1e-4) o.sigma = sigma;
  if (json.find("\"grid_scale\":") != std::string::npos) o.grid_scale = number("grid_scale");
  o.projection = stored_projection(db, json);
  if (HarmonicShapeDescriptor(o).info().parameters != json)
    fail(ErrorCode::not_supported, "cannot rebuild the descriptor of parameters " + json);
  return o;
}

// The classification's exact dcg run, failing unless it is fresh (or stale ones are allowed).
detail::RunRow fresh_run(const detail::Connection& db, const std::string& db_path, std::int64_t ps,
                         const detail::ClassificationInfo& cf, bool allow_stale) {
  const std::vector<detail::RunRow> runs = detail::runs_for(db, ps, cf.id, "dcg", "exact");
  const std::string fix = "run `distinct recompute " + db_path + " --classification " + cf.name + "` (exact, not --approx)";
  if (runs.empty()) fail(ErrorCode::not_found, "no exact distinction of classification '" + cf.name + "': " + fix);
  if (runs.front().state != "fresh" && !allow_stale)
    fail(ErrorCode::stale, "the distinction of classification '" + cf.name + "' is " + runs.front().state + ": " + fix);
  return runs.front();
}

// How parameter set `ps` samples and describes (its stored record).
SetRecipe set_recipe(const detail::Connection& db, std::int64_t ps) {
  Statement s = db.prepare(detail::statement("parameter_set_record"));
  s.bind(1, ps);
  if (!s.step()) fail(ErrorCode::not_found, "no parameter set " + std::to_string(ps));
  SetRecipe r;
  r.sampling.count = std::uint32_t(s.integer(2));
  r.sampling.seed = std::uint64_t(s.integer(3));
  r.hsd = hsd_options(db, s.text(0), s.text(1));
  return r;
}

}  // namespace

Corpus load_corpus(const detail::Connection& db, const std::string& db_path, std::int64_t ps_id,
                   const std::string& classification, const LoadWhat& what) {
  Corpus c;
  c.db_path = db_path;
  c.ps = detail::resolve_parameter_set(db, ps_id);
  const detail::ClassificationInfo cf = detail::resolve_classification(db, classification);
  c.classification = cf.name;
  c.classification_id = cf.id;
  c.P = c.ps.points;
  c.S = c.ps.scales.size();
  c.scales = c.ps.scales;
  c.dim = c.ps.dimension;
  const SetRecipe recipe = set_recipe(db, c.ps.id);
  c.sampling = recipe.sampling;
  c.hsd = recipe.hsd;
  const detail::RankedMeshes ranked = detail::ranked_meshes(db, c.ps.id);
  std::vector<std::int64_t> class_id(ranked.size(), 0);
  std::vector<std::string> class_name(ranked.size());
  {
    Statement s = db.prepare(detail::statement("class_members_of"));
    s.bind(1, cf.id);
    while (s.step()) {
      const std::size_t l = ranked.find(s.integer(0));
      if (l == SIZE_MAX) continue;
      class_id[l] = s.integer(1);
      class_name[l] = s.text(2);
    }
  }
  std::map<std::int64_t, std::string> names;
  {
    Statement s = db.prepare(detail::statement("mesh_names"));
    while (s.step()) names[s.integer(0)] = s.text(1);
  }
  std::vector<std::size_t> pick;  // corpus -> ranked
  std::map<std::int64_t, int> dense;
  for (std::size_t l = 0; l < ranked.size(); ++l) {
    if (class_id[l] == 0) continue;
    pick.push_back(l);
    c.ids.push_back(ranked.meshes[l].id);
    c.hashes.push_back(ranked.meshes[l].hash);
    c.keys.push_back(detail::content_key(ranked.meshes[l].hash));
    c.names.push_back(names[ranked.meshes[l].id]);
    c.class_names.push_back(class_name[l]);
    c.radius.push_back(ranked.meshes[l].radius_max);
    c.labels.push_back(dense.emplace(class_id[l], int(dense.size())).first->second);
  }
  c.n = pick.size();
  c.class_size.assign(dense.size(), 0);
  for (int l : c.labels) ++c.class_size[std::size_t(l)];
  const std::size_t m = ranked.size(), n = c.n, P = c.P;
  if (what.scores || what.run) {
    const detail::RunRow run = fresh_run(db, db_path, c.ps.id, cf, what.allow_stale);
    c.run_id = run.id;
    c.run_computed_at = run.computed_at;
  }
  // (After the run check: a database without distinction is told which command computes it.)
  if (c.n < 2)
    fail(ErrorCode::invalid_argument, "classification '" + cf.name + "' has " + std::to_string(c.n) +
                                          " classified meshes with descriptors: nothing to retrieve");
  const detail::RegionTable regions =
      what.regions || what.descriptors ? detail::read_regions(db, c.ps, ranked) : detail::RegionTable{};
  if (what.regions) {
    c.centres.resize(n * P);
    c.normals.resize(n * P);
    c.region_ids.resize(n * P);
    for (std::size_t e = 0; e < n; ++e)
      for (std::size_t p = 0; p < P; ++p) {
        const std::size_t r = pick[e] * P + p;
        c.centres[e * P + p] = regions.centres[r];
        c.normals[e * P + p] = regions.normals[r];
        c.region_ids[e * P + p] = regions.ids[r];
      }
    if (what.scores) {
      const std::string fix = "run `distinct recompute " + db_path + " --classification " + cf.name + "` (exact, not --approx)";
      std::vector<std::size_t> row_of_ranked(m * P, SIZE_MAX);
      for (std::size_t e = 0; e < n; ++e)
        for (std::size_t p = 0; p < P; ++p) row_of_ranked[pick[e] * P + p] = e * P + p;
      c.score.assign(c.S, std::vector<double>(n * P, detail::kAbsent));
      Statement s = db.prepare(detail::statement("run_scores"));
      s.bind(1, c.run_id);
      while (s.step()) {
        auto it = regions.row_of.find(s.integer(0));
        const std::size_t scale = std::size_t(s.integer(1));
        if (it == regions.row_of.end() || scale >= c.S || row_of_ranked[it->second] == SIZE_MAX) continue;
        c.score[scale][row_of_ranked[it->second]] = s.type(2) == SQLITE_NULL ? kNaN : s.real(2);
      }
      for (auto& v : c.score)
        for (double& x : v)
          if (x == detail::kAbsent) {
            if (!what.allow_stale) fail(ErrorCode::stale, "distinction scores are missing for some regions: " + fix);
            x = kNaN;  // a mesh added since the (stale) run: unscored
          }
    }
  }
  if (what.descriptors) {
    std::vector<float> all;
    c.desc.resize(c.S);
    for (std::size_t s = 0; s < c.S; ++s) {
      detail::read_scale_descriptors(db, c.ps, s, regions, all);
      c.desc[s].resize(n * P * c.dim);
      for (std::size_t e = 0; e < n; ++e)
        std::memcpy(c.desc[s].data() + e * P * c.dim, all.data() + pick[e] * P * c.dim, P * c.dim * sizeof(float));
    }
  }
  if (what.profiles) {
    std::vector<float> all;
    std::vector<char> fresh;
    c.prof.resize(c.S);
    for (std::size_t s = 0; s < c.S; ++s) {
      detail::read_profiles(db, c.ps, s, ranked, all, fresh);
      for (std::size_t a : pick)
        for (std::size_t b : pick)
          if (a != b && !fresh[a * m + b])
            fail(ErrorCode::stale, "distance profiles at scale " + std::to_string(c.ps.scales[s]) +
                                       " are missing or stale: run `distinct recompute " + db_path + " --classification " +
                                       cf.name + " --profile-budget unlimited` (exact, not --approx; an exact run "
                                       "over its budget keeps no profiles, and evaluation reads every pair's)");
      c.prof[s].resize(n * P * n);
      for (std::size_t e = 0; e < n; ++e)
        for (std::size_t p = 0; p < P; ++p) {
          const float* src = all.data() + (pick[e] * P + p) * m;
          float* dst = c.prof[s].data() + (e * P + p) * n;
          for (std::size_t f = 0; f < n; ++f) dst[f] = src[pick[f]];
        }
    }
  }
  return c;
}

void nearest_other_class(const Connection& db, const Corpus& c, std::size_t scale, bool allow_stale, std::vector<float>& o1,
                         std::vector<float>& o2, std::vector<std::uint32_t>& a1) {
  constexpr float kInf = std::numeric_limits<float>::infinity();
  const std::size_t n = c.n, P = c.P;
  o1.assign(n * P, kInf);
  o2.assign(n * P, kInf);
  a1.assign(n * P, UINT32_MAX);
  std::unordered_map<std::int64_t, std::size_t> at;
  for (std::size_t e = 0; e < n; ++e) at.emplace(c.ids[e], e);
  std::vector<std::uint8_t> seen(n * n, 0);
  std::size_t fresh = 0;
  Statement s = db.prepare(statement("profiles_of_scale"));
  s.bind(1, c.ps.id).bind(2, std::int64_t(scale));
  while (s.step()) {
    const auto ia = at.find(s.integer(0)), ib = at.find(s.integer(1));
    if (ia == at.end() || ib == at.end() || ia == ib) continue;
    const std::size_t a = ia->second, b = ib->second;
    if (s.text(3) != profile_hash(c.hashes[a]) || s.text(4) != profile_hash(c.hashes[b])) continue;  // other contents: missing
    const auto blob = s.blob(2);
    if (blob.size() != P * sizeof(float)) fail(ErrorCode::corruption, "profile of the wrong size");
    if (!seen[a * n + b]) ++fresh;
    seen[a * n + b] = 1;
    if (c.labels[b] < 0 || c.labels[b] == c.labels[a]) continue;
    const float* v = reinterpret_cast<const float*>(blob.data());
    for (std::size_t p = 0; p < P; ++p) offer_nearest(v[p], std::uint32_t(b), o1[a * P + p], o2[a * P + p], a1[a * P + p]);
  }
  if (fresh != n * (n - 1) && !allow_stale)
    fail(ErrorCode::stale, "distance profiles at scale " + std::to_string(c.ps.scales[scale]) +
                               " are missing or stale: run `distinct recompute " + c.db_path + " --classification " +
                               c.classification + " --profile-budget unlimited` (exact, not --approx; an exact run "
                               "over its budget keeps no profiles)");
}

std::vector<std::vector<float>> vertex_saliencies(detail::Connection& db, bool writable, const std::vector<std::int64_t>& ids,
                                                  const std::vector<std::string>& hashes, const std::vector<std::string>& names,
                                                  const std::vector<Mesh>& meshes, unsigned threads) {
  const std::size_t n = ids.size();
  std::vector<std::vector<float>> vs(n);
  std::vector<char> fresh(n, 0);
  {
    Statement s = db.prepare(detail::statement("saliency_of"));
    for (std::size_t i = 0; i < n; ++i) {
      s.reset();
      s.bind(1, ids[i]);
      if (!s.step() || s.text(0) != hashes[i]) continue;
      const auto blob = s.blob(1);
      if (blob.size() % sizeof(float) != 0) fail(ErrorCode::corruption, names[i] + ": saliency of a bad size");
      vs[i].resize(blob.size() / sizeof(float));
      if (!blob.empty()) std::memcpy(vs[i].data(), blob.data(), blob.size());
      fresh[i] = 1;
    }
  }
  std::vector<std::string> errors(n);
  detail::parallel_for(n, threads, 1, [&](std::size_t b, std::size_t e, unsigned) {
    for (std::size_t i = b; i < e; ++i) {
      if (fresh[i] && vs[i].size() == meshes[i].vertices.size()) continue;
      fresh[i] = 0;
      Result<std::vector<float>> v = mesh_saliency(meshes[i]);
      if (!v.ok()) errors[i] = names[i] + ": " + v.status().message();
      else vs[i] = std::move(*v);
    }
  });
  for (const std::string& e : errors)
    if (!e.empty()) fail(ErrorCode::invalid_argument, e);
  if (writable)  // derived data: stored if the write lock is free now, never waited for
    try_write_derived(db, [&] {
      Transaction tx(db);
      Statement del = db.prepare(statement("delete_saliency")), put = db.prepare(statement("put_saliency"));
      for (std::size_t i = 0; i < n; ++i) {
        if (fresh[i]) continue;
        del.reset();
        del.bind(1, ids[i]).run();
        put.reset();
        put.bind(1, ids[i]).bind(2, hashes[i]).bind_blob(3, vs[i].data(), vs[i].size() * sizeof(float)).run();
      }
      tx.commit();
    });
  return vs;
}

std::vector<double> region_saliency(detail::Connection& db, bool writable, const Corpus& c, unsigned threads) {
  std::vector<Mesh> meshes(c.n);
  for (std::size_t i = 0; i < c.n; ++i) meshes[i] = detail::read_geometry(db, c.ids[i], true);
  const std::vector<std::vector<float>> vs = vertex_saliencies(db, writable, c.ids, c.hashes, c.names, meshes, threads);
  std::vector<double> out(c.n * c.P);
  for (std::size_t i = 0; i < c.n; ++i) {
    const std::vector<double> at = saliency_at(meshes[i], vs[i], std::span<const Vec3>(c.centres.data() + i * c.P, c.P));
    std::copy(at.begin(), at.end(), out.begin() + std::ptrdiff_t(i * c.P));
  }
  return out;
}

std::vector<float> stored_centroids(detail::Connection& db, bool writable, const std::vector<std::int64_t>& ids,
                                    const std::vector<std::string>& hashes, const std::vector<std::string>& names,
                                    const HsdOptions& options, unsigned threads) {
  const HarmonicShapeDescriptor hsd(options);
  const DescriptorInfo info = hsd.info();
  const std::string key = info.kind + " v" + std::to_string(info.version) + " " + info.parameters;
  const std::size_t n = ids.size(), dim = info.dimension;
  std::vector<float> x(n * dim, 0.0f);
  std::vector<std::size_t> missing;
  {
    Statement s = db.prepare(detail::statement("centroid_descriptor_of"));
    for (std::size_t i = 0; i < n; ++i) {
      s.reset();
      s.bind(1, ids[i]).bind(2, key);
      if (s.step() && s.text(0) == hashes[i] && s.blob(1).size() == dim * sizeof(float))
        std::memcpy(x.data() + i * dim, s.blob(1).data(), dim * sizeof(float));
      else
        missing.push_back(i);
    }
  }
  if (missing.empty()) return x;
  std::vector<Mesh> meshes(missing.size());
  for (std::size_t k = 0; k < missing.size(); ++k) meshes[k] = detail::read_geometry(db, ids[missing[k]], true);
  std::vector<std::string> errors(missing.size());
  detail::parallel_for(missing.size(), std::max(1u, threads), 1, [&](std::size_t b, std::size_t e, unsigned) {
    for (std::size_t k = b; k < e; ++k) {
      Result<std::vector<float>> v = centroid_descriptor(meshes[k], hsd);
      if (!v.ok()) errors[k] = names[missing[k]] + ": centroid descriptor: " + v.status().message();
      else std::memcpy(x.data() + missing[k] * dim, v->data(), dim * sizeof(float));
    }
  });
  for (const std::string& e : errors)
    if (!e.empty()) fail(ErrorCode::invalid_argument, e);
  if (writable)  // derived data: stored if the write lock is free now, never waited for
    try_write_derived(db, [&] {
      Transaction tx(db);
      Statement put = db.prepare(statement("put_centroid_descriptor"));
      for (std::size_t i : missing) {
        put.reset();
        put.bind(1, ids[i]).bind(2, key).bind(3, hashes[i]).bind_blob(4, x.data() + i * dim, dim * sizeof(float)).run();
      }
      tx.commit();
    });
  return x;
}

std::vector<float> centroid_distances(detail::Connection& db, bool writable, const Corpus& c, unsigned threads) {
  std::vector<float> x = stored_centroids(db, writable, c.ids, c.hashes, c.names, c.hsd, threads);
  Result<std::vector<float>> d = centroid_distance_matrix(std::move(x), HarmonicShapeDescriptor(c.hsd).info().dimension, threads);
  if (!d.ok()) fail(d.status().code(), "centroid descriptor: " + d.status().message());
  return std::move(*d);
}

}  // namespace distinct::detail
