// Database::evaluate, the leave-one-out evaluation of retrieval (paper Sec. 5, Table I; README
// "Retrieval"): the corpus read from the store once (store/corpus.h: classified meshes with
// fresh descriptors, their regions, descriptors, exact distance profiles and stored
// distinction), the paper-protocol selections persisted for SQL, saliency and centroid
// descriptors kept per mesh; the evaluation itself runs in memory (retrieval/leave_one_out.cpp).
#include <algorithm>
#include <chrono>
#include <sstream>

#include "distinct/evaluation.h"
#include "distinct/store.h"
#include "retrieval/retriever.h"
#include "store/corpus.h"
#include "store/database_impl.h"
#include "util/clock.h"
#include "util/failure.h"
#include "util/text.h"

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
  return detail::parse_named(name, {Selection::distinction, Selection::random, Selection::likelihood, Selection::saliency,
                              Selection::centroid, Selection::oracle, Selection::predicted},
                             selection_name, out);
}

const char* protocol_name(Protocol p) { return p == Protocol::strict ? "strict" : "paper"; }

bool parse_protocols(const std::string& name, std::vector<Protocol>& out) {
  if (name != "strict" && name != "paper" && name != "both") return false;
  out.clear();
  if (name != "paper") out.push_back(Protocol::strict);
  if (name != "strict") out.push_back(Protocol::paper);
  return true;
}

namespace {

using detail::centroid_distances;
using detail::Corpus;
using detail::load_corpus;
using detail::LoadWhat;
using detail::region_saliency;
using detail::Retriever;
using detail::Statement;
using detail::Clock;
using detail::seconds_since;

}  // namespace

namespace {

// The rows of one evaluation (Database::evaluate without the plain pass and comparisons).
Result<EvaluationReport> evaluate_rows(Database::Impl* impl_, const EvaluationOptions& o) {
  return detail::guarded([&]() -> Result<EvaluationReport> {
    const auto t0 = Clock::now();
    for (std::size_t k : o.ks) {
      if (k == 0) return Status(ErrorCode::invalid_argument, "K must be at least 1");
      // Fewer regions than K: only the fallback can match them (as many pairs as there are, x K / k).
      if (k > o.settings.max_regions && o.settings.max_regions != 0 && !o.settings.research.fallback)
        return Status(ErrorCode::invalid_argument, "K = " + std::to_string(k) + " is larger than the " +
                                                       std::to_string(o.settings.max_regions) +
                                                       " regions selected per mesh (the paper's matching, --plain, "
                                                       "needs K of them)");
    }
    const detail::EvaluationNeeds needs = detail::evaluation_needs(o);
    if (o.settings.search == CandidateSearch::flann && (needs.k2 || o.settings.research.sqrt_descriptors) && needs.strict_distinction)
      return Status(ErrorCode::invalid_argument,
                    "--search flann needs one index per query under the strict protocol's distinction (its selection "
                    "leaves each query out): evaluate it with --protocol paper, or use --search exhaustive");
    if (o.methods.empty() || o.ks.empty() || o.protocols.empty())
      return Status(ErrorCode::invalid_argument, "nothing to evaluate: give methods, K and protocols");
    LoadWhat what;
    what.profiles = true;
    what.descriptors = needs.descriptors;
    Corpus loaded = load_corpus(*impl_->db, impl_->path, o.parameter_set, o.classification, what);
    std::vector<std::vector<float>> raw;  // likelihood is of the descriptors as computed
    if (o.settings.research.sqrt_descriptors) {
      if (needs.likelihood) raw = loaded.desc;
      for (auto& d : loaded.desc) detail::sqrt_all(d);
    }
    const Corpus& c = loaded;
    const std::size_t s1 = detail::scale_index(c.ps, o.settings.research.k1_scale);
    Retriever R(c, o.settings);
    detail::prepare_retriever(c, R, o, raw);
    raw.clear();
    if (needs.saliency) R.set_saliency(region_saliency(*impl_->db, !impl_->read_only, c, o.settings.threads));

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
          name << (scope == 0 ? "scale " : o.settings.research.max_over_scales ? "best scale" : "all scales");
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
    std::vector<float> centroid;
    if (needs.centroid) centroid = centroid_distances(*impl_->db, !impl_->read_only, c, std::max(1u, o.settings.threads));
    detail::EvaluationInputs in;
    in.centroid = &centroid;
    in.progress = o.progress;
    detail::evaluate_corpus(c, R, o, in, rep);
    return rep;
  });
}

}  // namespace

Result<EvaluationReport> Database::evaluate(const EvaluationOptions& o) {
  Result<EvaluationReport> r = evaluate_rows(impl_.get(), o);
  if (!r.ok() || !o.against_plain) {
    if (r.ok()) r->comparisons = compare_rows(r->rows, {}, o.resamples);
    return r;
  }
  EvaluationOptions p = o;
  p.settings = o.settings.as_plain();  // every other setting as given (--sqrt, --search, ...)
  p.methods = {Selection::distinction};
  p.keep_distances = false;
  p.against_plain = false;
  Result<EvaluationReport> plain = evaluate_rows(impl_.get(), p);
  if (!plain.ok()) return plain.status();
  r->plain_rows = std::move(plain->rows);
  r->comparisons = compare_rows(r->rows, r->plain_rows, o.resamples);
  return r;
}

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

Result<LearnedProjection> Database::learn_projection(const std::string& classification, std::int64_t parameter_set,
                                                    const ProjectionLearning& options) {
  return detail::guarded([&]() -> Result<LearnedProjection> {
    LoadWhat what;
    what.regions = false;
    what.scores = false;
    what.descriptors = true;
    const Corpus c = load_corpus(*impl_->db, impl_->path, parameter_set, classification, what);
    std::vector<LabelledDescriptors> scales(c.S);
    for (std::size_t s = 0; s < c.S; ++s) {
      LabelledDescriptors& d = scales[s];
      d.rows = c.n * c.P;
      d.dim = c.dim;
      d.values = c.desc[s].data();
      d.mesh.resize(d.rows);
      for (std::size_t r = 0; r < d.rows; ++r) d.mesh[r] = std::uint32_t(r / c.P);
      d.labels = c.labels;
    }
    Result<LearnedProjection> learned = distinct::learn_projection(scales, options);
    if (learned.ok()) {
      // Every corpus mesh is classified (load_corpus keeps no other), so every one's label
      // shaped the map: its provenance.
      std::vector<std::string>& trained = learned->projection.trained_on;
      trained = c.hashes;
      std::sort(trained.begin(), trained.end());
      trained.erase(std::unique(trained.begin(), trained.end()), trained.end());
    }
    return learned;
  });
}

Result<ProjectionUse> Database::projection_use(const std::string& classification, std::int64_t parameter_set) {
  return detail::guarded([&]() -> Result<ProjectionUse> {
    LoadWhat what;
    what.regions = false;
    what.scores = false;
    const Corpus c = load_corpus(*impl_->db, impl_->path, parameter_set, classification, what);
    ProjectionUse u;
    u.members = c.n;
    const Projection* p = c.hsd.projection.get();
    if (!p) return u;
    u.id = p->id();
    std::vector<std::string> trained;  // sorted (the statement orders them)
    Statement s = impl_->prepare("projection_training_of");
    s.bind(1, u.id);
    while (s.step()) trained.push_back(s.text(0));
    u.provenance = !trained.empty();
    u.trained_meshes = trained.size();
    for (const std::string& h : c.hashes)
      if (std::binary_search(trained.begin(), trained.end(), h)) ++u.members_trained;
    return u;
  });
}

}  // namespace distinct
