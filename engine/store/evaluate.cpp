// The store's side of retrieval (paper Sec. 5, Table I; README "Retrieval"): the corpus read
// from the store once (classified meshes with fresh descriptors, their regions,
// descriptors, exact distance profiles and stored distinction), the paper-protocol selections
// persisted for SQL, mesh saliency kept per mesh content, the centroid descriptors from the
// stored geometry; then the evaluation itself runs in memory (retrieval/leave_one_out.cpp) and
// queries against prepared targets (PreparedRetrieval).
#include <cblas.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <numeric>
#include <optional>
#include <sstream>

#include "distinct/evaluation.h"
#include "distinct/store.h"
#include "store/database_impl.h"
#include "store/tables.h"
#include "util/blas.h"
#include "util/failure.h"
#include "util/huge_pages.h"
#include "util/norms.h"
#include "util/parallel.h"
#include "util/sha256.h"
#include "util/text.h"
#include "util/random.h"
#include "retrieval/retriever.h"
#include "retrieval/strict.h"

namespace distinct {

const char* selection_name(Selection s) {
  switch (s) {
    case Selection::distinction: return "distinction";
    case Selection::random: return "random";
    case Selection::likelihood: return "likelihood";
    case Selection::saliency: return "saliency";
    case Selection::centroid: return "centroid";
    case Selection::oracle: return "oracle";
    case Selection::predicted: return "predicted";
  }
  return "distinction";
}

bool parse_selection(const std::string& name, Selection& out) {
  for (Selection s : {Selection::distinction, Selection::random, Selection::likelihood, Selection::saliency,
                      Selection::centroid, Selection::oracle, Selection::predicted})
    if (name == selection_name(s)) {
      out = s;
      return true;
    }
  return false;
}

const char* protocol_name(Protocol p) { return p == Protocol::strict ? "strict" : "paper"; }

namespace {

using detail::fail;
using detail::Statement;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr float kInfF = std::numeric_limits<float>::infinity();
using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

using detail::rank_key;
using detail::Retriever;
using detail::FusionPart;
using detail::build_matcher;
using detail::fuse;
using detail::predicted_from_rows;
using detail::sqrt_all;
using detail::squared_norm;
using detail::number_text;
using detail::retrieval_matcher_options;

// The HSD options of a parameter set, from its canonical parameters (kind "hsd").
HsdOptions hsd_options(const std::string& kind, const std::string& json) {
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
  if (HarmonicShapeDescriptor(o).info().parameters != json)
    fail(ErrorCode::not_supported, "cannot rebuild the descriptor of parameters " + json);
  return o;
}

// How the meshes of parameter set `ps` were sampled and described (its stored record).
struct SetRecipe {
  SamplingOptions sampling;
  HsdOptions hsd;
};
SetRecipe set_recipe(const detail::Connection& db, std::int64_t ps) {
  Statement s = db.prepare(detail::statement("parameter_set_record"));
  s.bind(1, ps);
  if (!s.step()) fail(ErrorCode::not_found, "no parameter set " + std::to_string(ps));
  SetRecipe r;
  r.sampling.count = std::uint32_t(s.integer(2));
  r.sampling.seed = std::uint64_t(s.integer(3));
  r.hsd = hsd_options(s.text(0), s.text(1));
  return r;
}

// What retrieval reads from the store: the classified meshes with fresh descriptors of one
// parameter set, in mesh id order.
struct Corpus : detail::RetrievalCorpus {
  detail::ParameterSetInfo ps;
  std::string classification, db_path;
  HsdOptions hsd;
  SamplingOptions sampling;
  std::vector<std::string> hashes, names, class_names;  // per mesh
  std::vector<std::int64_t> region_ids;         // n x P
  std::int64_t run_id = 0;                      // the exact dcg run the scores are from
  std::string run_computed_at;
};

// What load_corpus reads beyond the meshes and their classes. `run`: only check that the
// classification's exact distinction is fresh (and note its id), as `scores` does.
struct LoadWhat {
  bool regions = true, profiles = false, descriptors = false, scores = true, run = false;
};

// The classification's exact dcg run, failing unless it is fresh.
detail::RunRow fresh_run(const detail::Connection& db, const std::string& db_path, std::int64_t ps,
                         const detail::ClassificationInfo& cf) {
  const std::vector<detail::RunRow> runs = detail::runs_for(db, ps, cf.id, "dcg", "exact");
  const std::string fix = "run `distinct recompute " + db_path + " --classification " + cf.name + "` (exact, not --approx)";
  if (runs.empty()) fail(ErrorCode::not_found, "no exact distinction of classification '" + cf.name + "': " + fix);
  if (runs.front().state != "fresh")
    fail(ErrorCode::stale, "the distinction of classification '" + cf.name + "' is " + runs.front().state + ": " + fix);
  return runs.front();
}

Corpus load_corpus(const detail::Connection& db, const std::string& db_path, std::int64_t ps_id,
                   const std::string& classification, const LoadWhat& what) {
  Corpus c;
  c.db_path = db_path;
  c.ps = detail::resolve_parameter_set(db, ps_id);
  const detail::ClassificationInfo cf = detail::resolve_classification(db, classification);
  c.classification = cf.name;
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
    const detail::RunRow run = fresh_run(db, db_path, c.ps.id, cf);
    c.run_id = run.id;
    c.run_computed_at = run.computed_at;
  }
  // (After the run check: a database without distinction is told which command computes it.)
  if (c.n < 2)
    fail(ErrorCode::invalid_argument, "classification '" + cf.name + "' has " + std::to_string(c.n) +
                                          " classified meshes with descriptors: nothing to retrieve");
  if (what.regions) {
    const detail::RegionTable regions = detail::read_regions(db, c.ps, ranked);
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
      for (const auto& v : c.score)
        for (double x : v)
          if (x == detail::kAbsent) fail(ErrorCode::stale, "distinction scores are missing for some regions: " + fix);
    }
  }
  if (what.descriptors) {
    std::vector<float> all;
    c.desc.resize(c.S);
    for (std::size_t s = 0; s < c.S; ++s) {
      detail::read_scale_descriptors(db, c.ps, s, ranked, all);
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
                                       cf.name + "` (exact, not --approx)");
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

// Mesh saliency per vertex of each mesh (ids, content hashes, names, geometry): the stored
// values where they are of the current content, else computed (in parallel) and, when the
// database is writable, stored in vertex_saliency.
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
  if (writable) {
    detail::Transaction tx(db);
    Statement del = db.prepare(detail::statement("delete_saliency")), put = db.prepare(detail::statement("put_saliency"));
    for (std::size_t i = 0; i < n; ++i) {
      if (fresh[i]) continue;
      del.reset();
      del.bind(1, ids[i]).run();
      put.reset();
      put.bind(1, ids[i]).bind(2, hashes[i]).bind_blob(3, vs[i].data(), vs[i].size() * sizeof(float)).run();
    }
    tx.commit();
  }
  return vs;
}

// Saliency at every region centre of the corpus (n x P), from vertex_saliencies().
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

// The centroid descriptor of each mesh (ids, content hashes, names), n x dim: the stored ones
// where they are of the current content and descriptor, else computed from the stored
// geometry (in parallel) and, when the database is writable, stored in centroid_descriptors.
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
  if (writable) {
    detail::Transaction tx(db);
    Statement put = db.prepare(detail::statement("put_centroid_descriptor"));
    for (std::size_t i : missing) {
      put.reset();
      put.bind(1, ids[i]).bind(2, key).bind(3, hashes[i]).bind_blob(4, x.data() + i * dim, dim * sizeof(float)).run();
    }
    tx.commit();
  }
  return x;
}

// Centroid descriptors of every corpus mesh, as n x n distances.
std::vector<float> centroid_distances(detail::Connection& db, bool writable, const Corpus& c, unsigned threads) {
  std::vector<float> x = stored_centroids(db, writable, c.ids, c.hashes, c.names, c.hsd, threads);
  Result<std::vector<float>> d = centroid_distance_matrix(std::move(x), HarmonicShapeDescriptor(c.hsd).info().dimension, threads);
  if (!d.ok()) fail(d.status().code(), "centroid descriptor: " + d.status().message());
  return std::move(*d);
}

}  // namespace

Result<EvaluationReport> Database::evaluate(const EvaluationOptions& o) {
  return detail::guarded([&]() -> Result<EvaluationReport> {
    const auto t0 = Clock::now();
    bool want_k2 = false;
    for (std::size_t k : o.ks) {
      if (k == 0) return Status(ErrorCode::invalid_argument, "K must be at least 1");
      if (k > 1) want_k2 = true;
      if (k > o.settings.max_regions && o.settings.max_regions != 0)
        return Status(ErrorCode::invalid_argument, "K = " + std::to_string(k) + " is larger than the " +
                                                       std::to_string(o.settings.max_regions) + " regions selected per mesh");
    }
    bool strict_distinction = false;
    for (Selection m : o.methods)
      for (Protocol p : o.protocols) strict_distinction |= m == Selection::distinction && p == Protocol::strict;
    if (o.settings.search == CandidateSearch::flann && (want_k2 || o.settings.sqrt_descriptors) && strict_distinction)
      return Status(ErrorCode::invalid_argument,
                    "--search flann needs one index per query under the strict protocol's distinction (its selection "
                    "leaves each query out): evaluate it with --protocol paper, or use --search exhaustive");
    if (o.methods.empty() || o.ks.empty() || o.protocols.empty())
      return Status(ErrorCode::invalid_argument, "nothing to evaluate: give methods, K and protocols");
    bool want_likelihood = false;
    for (Selection m : o.methods) want_likelihood |= m == Selection::likelihood;
    LoadWhat what;
    what.profiles = true;
    what.descriptors = detail::evaluation_needs_descriptors(o);
    Corpus loaded = load_corpus(*impl_->db, impl_->path, o.parameter_set, o.classification, what);
    std::vector<std::vector<float>> raw;  // likelihood is of the descriptors as computed
    if (o.settings.sqrt_descriptors) {
      if (want_likelihood) raw = loaded.desc;
      for (auto& d : loaded.desc) detail::sqrt_all(d);
    }
    const Corpus& c = loaded;
    const std::size_t s1 = detail::scale_index(c.ps, o.settings.k1_scale);
    Retriever R(c, o.settings);
    detail::prepare_retriever(c, R, o, raw);
    raw.clear();
    for (Selection m : o.methods)
      if (m == Selection::saliency) R.set_saliency(region_saliency(*impl_->db, !impl_->read_only, c, o.settings.threads));

    EvaluationReport rep;
    rep.classification = c.classification;
    rep.meshes = c.n;
    rep.names = c.names;
    rep.scales = c.ps.scales;
    {
      std::size_t queries = 0;
      for (std::size_t q = 0; q < c.n; ++q) queries += c.class_size[std::size_t(c.labels[q])] >= 2;
      if (queries == 0)
        return Status(ErrorCode::invalid_argument, "no class of '" + c.classification + "' has two members: nothing to evaluate");
    }
    // The paper-protocol selections of each selecting method, kept for SQL (selection_status).
    if (!impl_->read_only) {
      std::ostringstream settings;
      settings << "{\"spacing\":" << o.settings.spacing << ",\"max_regions\":" << o.settings.max_regions
               << ",\"seed\":" << o.settings.seed << "}";
      detail::Transaction tx(*impl_->db);
      Statement del = impl_->prepare("delete_selection_set"), put = impl_->prepare("put_selection");
      detail::SelectionScratch w;
      bool k1 = false, k2 = false;
      for (std::size_t k : o.ks) (k == 1 ? k1 : k2) = true;
      for (Selection method : o.methods) {
        if (method == Selection::centroid || method == Selection::oracle || method == Selection::predicted) continue;
        for (int scope = 0; scope < 2; ++scope) {
          if ((scope == 0 && !k1) || (scope == 1 && !k2)) continue;
          std::ostringstream name;
          name << (scope == 0 ? "scale " : o.settings.max_over_scales ? "best scale" : "all scales");
          if (scope == 0) name << c.ps.scales[s1];
          del.reset();
          del.bind(1, c.run_id).bind(2, selection_name(method)).bind(3, name.str()).bind(4, settings.str()).run();
          for (std::size_t t = 0; t < c.n; ++t) {
            const std::vector<std::uint32_t> sel = R.select(t, method, scope == 0 ? 1 : 2, Protocol::paper, SIZE_MAX, w);
            for (std::size_t k = 0; k < sel.size(); ++k) {
              put.reset();
              put.bind(1, c.run_id).bind(2, selection_name(method)).bind(3, name.str()).bind(4, settings.str())
                  .bind(5, c.run_computed_at).bind(6, c.ids[t]).bind(7, c.hashes[t]).bind(8, std::int64_t(k))
                  .bind(9, c.region_ids[t * c.P + sel[k]]).run();
            }
          }
          ++rep.selection_sets;
        }
      }
      tx.commit();
    }
    rep.load_seconds = seconds_since(t0);
    bool want_centroid = o.settings.centroid_weight > 0;
    for (Selection m : o.methods) want_centroid |= m == Selection::centroid;
    std::vector<float> centroid;
    if (want_centroid) centroid = centroid_distances(*impl_->db, !impl_->read_only, c, std::max(1u, o.settings.threads));
    detail::EvaluationInputs in;
    in.centroid = &centroid;
    in.progress = o.progress;
    detail::evaluate_corpus(c, R, o, in, rep);
    return rep;
  });
}

// ---- Queries: targets prepared once, queried many times ----

struct PreparedRetrieval::Impl {
  const void* owner = nullptr;     // the Database::Impl it was prepared from
  RetrievalQuery o;
  std::string classification, db_path, fingerprint;
  std::int64_t classification_id = 0, run_id = 0;  // run_id: the distinction selected by (0: none)
  detail::ParameterSetInfo ps;
  SetRecipe recipe;
  std::size_t s1 = 0;
  std::vector<std::int64_t> ids;
  std::vector<std::string> names, class_names;
  std::vector<std::vector<std::uint32_t>> selected;  // per target: region point indices
  RegionMatcher matcher;
  // Fusion (RetrievalSettings::predicted_weight, centroid_weight): every descriptor of every
  // target ([scale] targets x points x dim, with squared norms) and the classes; the targets'
  // centroid descriptors (targets x dim).
  std::vector<int> labels;
  std::vector<std::vector<float>> all_desc, all_norm;
  std::vector<float> centroid;
  std::size_t centroid_dim = 0;
  bool from_target_set = false;  // the targets came from a stored target set
  double seconds = 0;
};

PreparedRetrieval::PreparedRetrieval() : impl_(std::make_unique<Impl>()) {}
PreparedRetrieval::PreparedRetrieval(PreparedRetrieval&&) noexcept = default;
PreparedRetrieval& PreparedRetrieval::operator=(PreparedRetrieval&&) noexcept = default;
PreparedRetrieval::~PreparedRetrieval() = default;
const RetrievalQuery& PreparedRetrieval::query() const { return impl_->o; }
std::size_t PreparedRetrieval::targets() const { return impl_->ids.size(); }
std::size_t PreparedRetrieval::target_regions() const { return impl_->matcher.points(); }
double PreparedRetrieval::seconds() const { return impl_->seconds; }
bool PreparedRetrieval::from_target_set() const { return impl_->from_target_set; }

namespace {

// What the targets of a prepared retrieval were read from: the meshes with fresh descriptors
// of the parameter set (ids, contents) and their classes. A query compares it again.
std::string corpus_fingerprint(const detail::Connection& db, std::int64_t ps, std::int64_t cf) {
  std::ostringstream f;
  {
    Statement s = db.prepare(detail::statement("ranked_meshes"));
    s.bind(1, ps);
    while (s.step()) f << s.integer(0) << ':' << s.text(1) << ';';
  }
  std::vector<std::pair<std::int64_t, std::int64_t>> members;
  Statement s = db.prepare(detail::statement("class_members_of"));
  s.bind(1, cf);
  while (s.step()) members.emplace_back(s.integer(0), s.integer(1));
  std::sort(members.begin(), members.end());
  for (const auto& [m, c] : members) f << m << '=' << c << ';';
  return f.str();
}

// A target set (migrations/0008_target_sets.sql): every target's selected regions (point
// indices in the order taken, their selection scores) and, for the scales the match uses,
// their descriptors as stored (before --sqrt), squared norms and match points.
struct TargetSet {
  std::vector<std::vector<std::uint32_t>> selected;
  std::vector<std::vector<double>> values;
  TargetPoints targets;  // start, points, desc (the matched scales; the others empty)
};

// Where a target set is kept and what it must have been made from.
struct TargetSetKey {
  std::int64_t ps = 0, classification = 0, run_id = 0;  // run_id 0: not by distinction
  std::string selection, corpus_sha256;
};

std::string sha256_text(const std::string& s) {
  detail::Sha256 h;
  h.update(s.data(), s.size());
  return h.hex();
}

// Everything a target's selection depends on besides the targets and the run: the method,
// the scores it ranks by (K = 1: one scale's; else the mean or best over scales), the
// greedy selection's settings, and the seed (random, and the order of unscored regions).
std::string target_set_selection(const RetrievalQuery& o, const detail::ParameterSetInfo& ps) {
  std::ostringstream k;
  k << selection_name(o.method) << "; ";
  if (o.k == 1) k << "scale " << number_text(ps.scales[detail::scale_index(ps, o.settings.k1_scale)]);
  else k << (o.settings.max_over_scales ? "best scale" : "all scales");
  k << "; spacing " << number_text(o.settings.spacing) << "; regions " << o.settings.max_regions << "; seed " << o.settings.seed;
  return k.str();
}

// The stored target set of `key` for targets `ids` (in order), or nothing when there is
// none, it was made from other targets or another run, or a row is malformed (derived data:
// selected afresh then). One pass, each blob copied once, straight into the matcher's arrays
// (reserved for `most` regions per target: no reallocation).
std::optional<TargetSet> read_target_set(const detail::Connection& db, const TargetSetKey& key, const std::vector<std::int64_t>& ids,
                                         std::size_t P, std::size_t dim, std::size_t most, const std::vector<std::size_t>& scales) {
  Statement head = db.prepare(detail::statement("target_set_of"));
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
  for (std::size_t s : scales) {
    T.desc[s].reserve(n * most * dim);
    detail::advise_huge_pages(T.desc[s].data(), n * most * dim * sizeof(float));
    T.norm[s].reserve(n * most);
  }
  Statement s = db.prepare(detail::statement("target_set_meshes_of"));
  s.bind(1, id);
  std::size_t t = 0;
  for (; s.step(); ++t) {
    if (t >= n || s.integer(0) != ids[t]) return std::nullopt;
    const auto regions = s.blob(1), scores = s.blob(2), points = s.blob(3), desc = s.blob(4), norms = s.blob(5);
    const std::size_t k = regions.size() / sizeof(std::uint32_t);
    if (regions.size() != k * sizeof(std::uint32_t) || k > most || scores.size() != k * sizeof(double) ||
        points.size() != 6 * k * sizeof(float) || desc.size() != S * k * dim * sizeof(float) || norms.size() != S * k * sizeof(float))
      return std::nullopt;
    set.selected[t].resize(k);
    set.values[t].resize(k);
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
    T.start[t + 1] = T.start[t] + k;
  }
  if (t != n) return std::nullopt;
  for (t = 0; t < n; ++t) T.start[t + 1] = T.start[t] + set.selected[t].size();
  return set;
}

// Replaces the target set of `key` in one transaction.
void write_target_set(detail::Connection& db, const TargetSetKey& key, const std::vector<std::int64_t>& ids,
                      const std::vector<std::size_t>& scales, const TargetSet& set) {
  const TargetPoints& T = set.targets;
  detail::Transaction tx(db);
  db.prepare(detail::statement("delete_target_set")).bind(1, key.ps).bind(2, key.classification).bind(3, key.selection).run();
  Statement head = db.prepare(detail::statement("put_target_set"));
  head.bind(1, key.ps).bind(2, key.classification).bind(3, key.selection).bind(4, key.corpus_sha256);
  if (key.run_id == 0) head.bind_null(5);
  else head.bind(5, key.run_id);
  head.run();
  const std::int64_t id = db.last_insert_rowid();
  Statement put = db.prepare(detail::statement("put_target_set_mesh"));
  std::vector<float> points, desc, norms;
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
      for (std::size_t j = 0; j < k; ++j) norms.push_back(squared_norm(d + j * T.dim, T.dim));
    }
    put.reset();
    put.bind(1, id).bind(2, ids[t]);
    put.bind_blob(3, set.selected[t].data(), k * sizeof(std::uint32_t));
    put.bind_blob(4, set.values[t].data(), k * sizeof(double));
    put.bind_blob(5, points.data(), points.size() * sizeof(float));
    put.bind_blob(6, desc.data(), desc.size() * sizeof(float));
    put.bind_blob(7, norms.data(), norms.size() * sizeof(float));
    put.run();
  }
  tx.commit();
}

// Every target's selection from the loaded corpus (regions, and the scores, descriptors or
// saliency the method ranks by), with the selected regions' descriptors read region by region.
TargetSet select_target_set(detail::Connection& db, bool writable, const Corpus& c, const RetrievalQuery& o,
                            const MatcherOptions& mo) {
  Retriever R(c, o.settings);
  if (o.method == Selection::likelihood) {
    std::vector<std::size_t> all(c.S);
    std::iota(all.begin(), all.end(), 0);
    R.need_likelihood(all);
  }
  if (o.method == Selection::saliency) R.set_saliency(region_saliency(db, writable, c, o.settings.threads));
  detail::SelectionScratch w;
  TargetSet set;
  set.selected.resize(c.n);
  set.values.resize(c.n);
  for (std::size_t t = 0; t < c.n; ++t) set.selected[t] = R.select(t, o.method, o.k, Protocol::paper, SIZE_MAX, w, &set.values[t]);
  TargetPoints& T = set.targets;
  T.dim = c.dim;
  T.start.assign(c.n + 1, 0);
  for (std::size_t t = 0; t < c.n; ++t) T.start[t + 1] = T.start[t] + set.selected[t].size();
  const std::size_t M = T.start[c.n];
  T.desc.assign(c.S, {});
  for (std::size_t s : mo.scales) T.desc[s].resize(M * c.dim);
  T.points.resize(M);
  Statement s = db.prepare(detail::statement("region_descriptors"));
  for (std::size_t t = 0; t < c.n; ++t)
    for (std::size_t j = 0; j < set.selected[t].size(); ++j) {
      const std::size_t r = t * c.P + set.selected[t][j], row = T.start[t] + j;
      T.points[row] = Retriever::point(c.centres[r], c.normals[r], c.radius[t]);
      s.reset();
      s.bind(1, c.region_ids[r]);
      std::size_t got = 0;
      while (s.step()) {
        const std::size_t si = std::size_t(s.integer(0));
        const auto blob = s.blob(1);
        if (si >= c.S || blob.size() != c.dim * sizeof(float))
          fail(ErrorCode::corruption, c.names[t] + ": descriptor rows do not match the parameter set");
        ++got;
        if (!T.desc[si].empty()) std::memcpy(T.desc[si].data() + row * c.dim, blob.data(), blob.size());
      }
      if (got != c.S) fail(ErrorCode::corruption, c.names[t] + ": descriptors missing");
    }
  return set;
}

std::unique_ptr<PreparedRetrieval::Impl> prepare(detail::Connection& db, bool writable, const std::string& path, const void* owner,
                          const RetrievalQuery& o) {
  const auto t0 = Clock::now();
  if (o.k == 0) fail(ErrorCode::invalid_argument, "--k must be at least 1");
  if (o.settings.max_regions != 0 && o.k > o.settings.max_regions)
    fail(ErrorCode::invalid_argument, "--k " + std::to_string(o.k) + " is larger than the " +
                                          std::to_string(o.settings.max_regions) + " regions selected per mesh (--regions)");
  if (o.method == Selection::centroid || o.method == Selection::oracle || o.method == Selection::predicted)
    fail(ErrorCode::invalid_argument, std::string("method '") + selection_name(o.method) +
                                          "' is an evaluation baseline (distinct eval), not a query method");
  // The meshes, classes and run first: enough to serve the targets from a stored target set.
  LoadWhat header;
  header.regions = false;
  header.scores = false;
  header.run = o.method == Selection::distinction;
  Corpus c = load_corpus(db, path, o.parameter_set, o.classification, header);
  auto out = std::make_unique<PreparedRetrieval::Impl>();
  PreparedRetrieval::Impl& p = *out;
  p.owner = owner;
  p.o = o;
  p.classification = c.classification;
  p.classification_id = detail::resolve_classification(db, c.classification).id;
  p.db_path = path;
  p.run_id = c.run_id;
  p.ps = c.ps;
  p.recipe = set_recipe(db, c.ps.id);
  p.s1 = detail::scale_index(c.ps, o.settings.k1_scale);
  p.ids = c.ids;
  p.names = c.names;
  p.class_names = c.class_names;
  p.labels = c.labels;
  p.fingerprint = corpus_fingerprint(db, c.ps.id, p.classification_id);
  const MatcherOptions mo = retrieval_matcher_options(o.settings, p.s1, c.S, o.k);
  TargetSetKey key;
  key.ps = c.ps.id;
  key.classification = p.classification_id;
  key.selection = target_set_selection(o, c.ps);
  key.corpus_sha256 = sha256_text(p.fingerprint);
  key.run_id = c.run_id;
  const std::size_t most = o.settings.max_regions == 0 ? c.P : std::min(c.P, o.settings.max_regions);
  std::optional<TargetSet> set = read_target_set(db, key, c.ids, c.P, c.dim, most, mo.scales);
  p.from_target_set = set.has_value();
  if (!set) {
    // Select afresh: every region (and, for distinction, its stored score) of every target.
    LoadWhat what;
    what.descriptors = o.method == Selection::likelihood || o.settings.predicted_weight > 0;
    what.scores = o.method == Selection::distinction;
    c = load_corpus(db, path, o.parameter_set, o.classification, what);
    set = select_target_set(db, writable, c, o, mo);
    if (writable) write_target_set(db, key, c.ids, mo.scales, *set);
  }
  p.selected = std::move(set->selected);
  TargetPoints T = std::move(set->targets);
  T.label = c.labels;
  if (o.settings.sqrt_descriptors) {
    for (auto& d : T.desc) sqrt_all(d);
    T.norm.clear();  // of the stored descriptors: the matcher computes those of the roots
  }
  if (o.method == Selection::distinction && o.settings.target_weight > 0)
    T.weight = Retriever::target_weights(set->values, o.settings.target_weight);
  p.matcher = build_matcher(std::move(T), mo);
  if (o.settings.predicted_weight > 0 && c.desc.empty()) {
    LoadWhat all;
    all.regions = all.scores = false;
    all.descriptors = true;
    c = load_corpus(db, path, o.parameter_set, o.classification, all);
  }
  if (o.settings.predicted_weight > 0) {
    p.all_norm.resize(c.S);
    for (std::size_t s = 0; s < c.S; ++s) {
      if (o.settings.sqrt_descriptors) sqrt_all(c.desc[s]);
      p.all_norm[s].resize(c.n * c.P);
      for (std::size_t r = 0; r < c.n * c.P; ++r) p.all_norm[s][r] = squared_norm(c.desc[s].data() + r * c.dim, c.dim);
    }
    p.all_desc = std::move(c.desc);
  }
  if (o.settings.centroid_weight > 0) {
    p.centroid_dim = HarmonicShapeDescriptor(p.recipe.hsd).info().dimension;
    p.centroid = stored_centroids(db, writable, c.ids, c.hashes, c.names, p.recipe.hsd, o.settings.threads);
  }
  p.seconds = seconds_since(t0);
  return out;
}

// Fails unless `p` was prepared from this database and what it was prepared from is unchanged.
void check_prepared(const detail::Connection& db, const void* owner, const PreparedRetrieval::Impl& p) {
  if (p.owner != owner)
    fail(ErrorCode::invalid_argument, "this prepared retrieval belongs to another open database (" + p.db_path + ")");
  const std::string again = "prepare it again (distinct query reads the store afresh each time)";
  if (p.run_id != 0) {
    const std::vector<detail::RunRow> runs = detail::runs_for(db, p.ps.id, p.classification_id, "dcg", "exact");
    if (runs.empty() || runs.front().id != p.run_id || runs.front().state != "fresh")
      fail(ErrorCode::stale, "the distinction of classification '" + p.classification +
                                 "' it selected by has changed since the retrieval was prepared: " + again);
  }
  if (corpus_fingerprint(db, p.ps.id, p.classification_id) != p.fingerprint)
    fail(ErrorCode::stale, "the meshes or classes of '" + p.classification + "' have changed since the retrieval was prepared: " + again);
}

// What a query brings: descriptors at every scale of the parameter set ([scale][point][dim]),
// points and radius.
struct QueryInput {
  std::string name;
  std::int64_t self_id = 0;  // a stored mesh: left out of the targets
  std::vector<float> values;
  std::vector<Vec3> centres, normals;
  double radius = 0;
  std::vector<float> centroid;  // its centroid descriptor (centroid fusion)
};

// The query's profile rows against every target ([scale] P x n: the distance of each query
// descriptor to the closest descriptor of each target), by one product per scale and block.
std::vector<std::vector<float>> query_profile_rows(const PreparedRetrieval::Impl& p, const QueryInput& in, unsigned threads) {
  const std::size_t S = p.ps.scales.size(), P = p.ps.points, dim = p.ps.dimension, n = p.ids.size();
  std::vector<std::vector<float>> rows(S, std::vector<float>(P * n, kInfF));
  std::vector<float> qn(P);
  for (std::size_t s = 0; s < S; ++s) {
    const float* Q = in.values.data() + s * P * dim;
    for (std::size_t i = 0; i < P; ++i) qn[i] = squared_norm(Q + i * dim, dim);
    constexpr std::size_t kBlock = 16;  // targets per product
    detail::parallel_for(n, threads, kBlock, [&](std::size_t b, std::size_t e, unsigned) {
      std::vector<float> g(P * (e - b) * P);
      const std::size_t cols = (e - b) * P;
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, int(P), int(cols), int(dim), 1.0f, Q, int(dim),
                  p.all_desc[s].data() + b * P * dim, int(dim), 0.0f, g.data(), int(cols));
      for (std::size_t i = 0; i < P; ++i)
        for (std::size_t t = b; t < e; ++t) {
          float best = kInfF;
          for (std::size_t j = 0; j < P; ++j) {
            const std::size_t col = (t - b) * P + j;
            best = std::min(best, qn[i] + p.all_norm[s][t * P + j] - 2.0f * g[i * cols + col]);
          }
          rows[s][i * n + t] = std::sqrt(std::max(0.0f, best));
        }
    });
  }
  return rows;
}

RetrievalReport run_query(const PreparedRetrieval::Impl& p, QueryInput in) {
  const RetrievalQuery& o = p.o;
  const std::size_t S = p.ps.scales.size(), P = p.ps.points, dim = p.ps.dimension;
  if (in.values.size() != S * P * dim || in.centres.size() != P || in.normals.size() != P)
    fail(ErrorCode::invalid_argument, in.name + ": its descriptors do not match the parameter set");
  const auto t0 = Clock::now();
  if (o.settings.sqrt_descriptors) sqrt_all(in.values);
  detail::SingleThreadedBlas blas_guard;
  QueryPoints Q;
  for (std::size_t s = 0; s < S; ++s) Q.desc.push_back(in.values.data() + s * P * dim);
  std::vector<MatchPoint> points(P);
  for (std::size_t i = 0; i < P; ++i) points[i] = Retriever::point(in.centres[i], in.normals[i], in.radius);
  Q.points = points;
  std::size_t self = SIZE_MAX;
  for (std::size_t t = 0; t < p.ids.size(); ++t)
    if (p.ids[t] == in.self_id) self = t;
  std::vector<float> d;
  std::vector<Match> matches;
  if (Status st = p.matcher.match(Q, o.k, d, &matches, self, std::max(1u, o.settings.threads)); !st.ok())
    fail(st.code(), st.message());
  const std::size_t n = p.ids.size();
  std::vector<float> pd, cd, tmp;
  std::vector<FusionPart> parts;
  if (o.settings.centroid_weight > 0) {
    if (in.centroid.size() != p.centroid_dim) fail(ErrorCode::internal, in.name + ": no centroid descriptor for the fusion");
    cd.assign(n, 0.0f);
    for (std::size_t t = 0; t < n; ++t) {
      double a = 0;
      for (std::size_t k = 0; k < p.centroid_dim; ++k) a += std::pow(double(in.centroid[k]) - p.centroid[t * p.centroid_dim + k], 2);
      cd[t] = float(std::sqrt(a));
    }
    parts.push_back({cd.data(), o.settings.centroid_weight});
  }
  if (o.settings.predicted_weight > 0) {
    const std::vector<std::vector<float>> rows = query_profile_rows(p, in, std::max(1u, o.settings.threads));
    std::vector<const float*> ptr;
    for (const auto& r : rows) ptr.push_back(r.data());
    predicted_from_rows(ptr, P, p.labels, self, o.settings, pd, tmp);
    parts.push_back({pd.data(), o.settings.predicted_weight});
  }
  if (!parts.empty()) fuse(d, self, parts, tmp);
  RetrievalReport rep;
  rep.query = in.name;
  std::vector<std::uint64_t> keys;
  for (std::size_t t = 0; t < p.ids.size(); ++t)
    if (t != self) keys.push_back(rank_key(d[t], t));
  std::sort(keys.begin(), keys.end());
  rep.targets = keys.size();
  const std::size_t top = o.top == 0 ? keys.size() : std::min(o.top, keys.size());
  for (std::size_t i = 0; i < top; ++i) {
    const std::size_t t = std::size_t(keys[i] & 0xffffffffu);
    RetrievalResult r;
    r.mesh = p.names[t];
    r.class_name = p.class_names[t];
    r.cost = d[t];
    for (const Correspondence& c : matches[t].pairs)
      r.pairs.push_back({c.query, p.selected[t][c.target], o.k == 1 ? p.ps.scales[p.s1] : 0.0, c.cost});
    rep.results.push_back(std::move(r));
  }
  rep.seconds = seconds_since(t0);
  return rep;
}

}  // namespace

Result<std::vector<float>> Database::vertex_saliency(const std::string& mesh) {
  return detail::guarded([&]() -> Result<std::vector<float>> {
    Result<StoredMesh> m = this->mesh(mesh);
    if (!m.ok()) return m.status();
    Statement s = impl_->prepare("mesh_content_hash");
    s.bind(1, m->id);
    if (!s.step()) return Status(ErrorCode::not_found, "no mesh named '" + mesh + "'");
    const std::string hash = s.text(0);
    return vertex_saliencies(*impl_->db, !impl_->read_only, {m->id}, {hash}, {mesh}, {m->mesh}, 1).front();
  });
}

Result<PreparedRetrieval> Database::prepare_retrieval(const RetrievalQuery& query) {
  return detail::guarded([&]() -> Result<PreparedRetrieval> {
    PreparedRetrieval p;
    p.impl_ = prepare(*impl_->db, !impl_->read_only, impl_->path, impl_.get(), query);
    return p;
  });
}

Result<RetrievalReport> Database::retrieve(const std::string& mesh, const PreparedRetrieval& prepared) {
  return detail::guarded([&]() -> Result<RetrievalReport> {
    check_prepared(*impl_->db, impl_.get(), *prepared.impl_);
    Result<StoredDescriptors> d = descriptors(mesh, prepared.impl_->ps.id);
    if (!d.ok()) return d.status();
    Result<StoredRegions> r = regions(mesh, prepared.impl_->ps.id);
    if (!r.ok()) return r.status();
    QueryInput in;
    in.name = mesh;
    in.self_id = d->mesh_id;
    {
      // Its radius alone (the frame's record, not every mesh's row with its counts).
      Statement s = impl_->prepare("mesh_record_by_id");
      s.bind(1, d->mesh_id);
      if (!s.step()) return Status(ErrorCode::not_found, "no mesh named '" + mesh + "'");
      in.radius = s.real(5);
    }
    in.values = std::move(d->values);
    in.centres = std::move(r->centres);
    in.normals = std::move(r->normals);
    if (prepared.impl_->o.settings.centroid_weight > 0) {
      Result<StoredMesh> m = this->mesh(mesh);
      if (!m.ok()) return m.status();
      Result<std::vector<float>> c = centroid_descriptor(m->mesh, HarmonicShapeDescriptor(prepared.impl_->recipe.hsd));
      if (!c.ok()) return Status(c.status().code(), mesh + ": centroid descriptor: " + c.status().message());
      in.centroid = std::move(*c);
    }
    return run_query(*prepared.impl_, std::move(in));
  });
}

Result<RetrievalReport> Database::retrieve(const Mesh& mesh, const std::string& label, const PreparedRetrieval& prepared) {
  return detail::guarded([&]() -> Result<RetrievalReport> {
    check_prepared(*impl_->db, impl_.get(), *prepared.impl_);
    const PreparedRetrieval::Impl& p = *prepared.impl_;
    DescribeOptions opt;
    opt.sampling = p.recipe.sampling;
    opt.scales = p.ps.scales;
    HarmonicShapeDescriptor hsd(p.recipe.hsd);
    Result<MeshDescriptors> md = describe_mesh(mesh, hsd, opt);
    if (!md.ok()) return Status(md.status().code(), label + ": " + md.status().message());
    QueryInput in;
    in.name = label;
    in.values = std::move(md->values);
    in.radius = md->frame.radius_max;
    for (const SurfacePoint& sp : md->points) {
      in.centres.push_back(sp.position);
      in.normals.push_back(sp.normal);
    }
    if (p.o.settings.centroid_weight > 0) {
      Result<std::vector<float>> c = centroid_descriptor(mesh, hsd);
      if (!c.ok()) return Status(c.status().code(), label + ": centroid descriptor: " + c.status().message());
      in.centroid = std::move(*c);
    }
    return run_query(p, std::move(in));
  });
}

Result<RetrievalReport> Database::retrieve(const std::string& mesh, const RetrievalQuery& query) {
  Result<PreparedRetrieval> p = prepare_retrieval(query);
  if (!p.ok()) return p.status();
  return retrieve(mesh, *p);
}

Result<RetrievalReport> Database::retrieve(const Mesh& mesh, const std::string& label, const RetrievalQuery& query) {
  Result<PreparedRetrieval> p = prepare_retrieval(query);
  if (!p.ok()) return p.status();
  return retrieve(mesh, label, *p);
}

}  // namespace distinct
