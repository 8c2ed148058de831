// distinct.Database, the long jobs (see database.h): ingest, classification, recompute,
// learned projections, evaluation and retrieval, with the GIL released while the library works.
#include "database.h"

namespace distinct::python {

py::dict PyDatabase::ingest(const std::vector<std::string>& paths, std::optional<std::uint32_t> points, std::optional<std::uint64_t> seed,
                std::optional<std::vector<double>> scales, unsigned threads, const std::string& projection) {
  IngestOptions o;
  o.points = points;
  o.seed = seed;
  o.scales = scales;
  o.threads = threads;
  if (!projection.empty()) o.hsd.projection = std::make_shared<const Projection>(take(read_projection(projection)));
  const Call call(*this);
  Result<IngestReport> r = without_gil([&] { return call.db().ingest(paths, o); });
  IngestReport rep = take(std::move(r));
  py::dict d;
  d["files"] = rep.files;
  d["added"] = rep.added;
  d["replaced"] = rep.replaced;
  d["duplicates"] = rep.duplicates;
  d["described"] = rep.described;
  d["parameter_set"] = rep.parameter_set_id;
  py::list failures;
  for (const IngestFailure& f : rep.failures) failures.append(py::make_tuple(f.path, error_code_name(f.status.code()), f.status.message()));
  d["failures"] = failures;
  d["notes"] = rep.notes;
  return d;
}

py::dict PyDatabase::learn_projection(const std::string& out, const std::string& classification, std::size_t samples, double ridge,
                          std::size_t rank, std::uint64_t seed, unsigned threads) {
  const Call call(*this);
  ProjectionLearning o;
  o.samples = samples;
  o.ridge = ridge;
  o.rank = rank;
  o.seed = seed;
  o.threads = threads;
  Result<LearnedProjection> r = without_gil([&] { return call.db().learn_projection(classification, 0, o); });
  LearnedProjection l = take(std::move(r));
  check(write_projection(l.projection, out));
  py::dict d;
  d["input"] = l.projection.input;
  d["output"] = l.projection.output;
  d["pairs"] = l.pairs;
  d["id"] = l.projection.id();
  d["trained_on"] = l.projection.trained_on.size();
  return d;
}

py::dict PyDatabase::projection_use(const std::string& classification, std::int64_t parameter_set) {
  const Call call(*this);
  const ProjectionUse u = take(call.db().projection_use(classification, parameter_set));
  py::dict d;
  d["id"] = u.id.empty() ? py::object(py::none()) : py::object(py::str(u.id));
  d["provenance"] = u.provenance;
  d["trained_meshes"] = u.trained_meshes;
  d["members"] = u.members;
  d["members_trained"] = u.members_trained;
  return d;
}

py::dict PyDatabase::classify(const std::string& name, const py::object& source) {
  Classification c;
  if (py::isinstance<py::dict>(source)) {
    // name -> class: one class per distinct value, at the root.
    std::map<std::string, std::size_t> index;
    for (const auto& [k, v] : py::reinterpret_borrow<py::dict>(source)) {
      if (!py::isinstance<py::str>(k) || !py::isinstance<py::str>(v))
        raise(Status(ErrorCode::invalid_argument, "classify: a dict of mesh name -> class name (both str)"));
      const std::string cls = v.cast<std::string>();
      auto [it, added] = index.emplace(cls, c.classes.size());
      if (added) c.classes.push_back(ClassEntry{cls, "", {}});
      c.classes[it->second].models.push_back(k.cast<std::string>());
    }
  } else if (py::isinstance<py::str>(source) || py::hasattr(source, "__fspath__")) {
    const std::string path = py::str(py::module_::import("os").attr("fspath")(source)).cast<std::string>();
    c = take(read_cla(path));
  } else {
    raise(Status(ErrorCode::invalid_argument, "classify: give a dict of mesh name -> class name or a .cla path"));
  }
  const Call call(*this);
  ClassifyReport r = take(call.db().classify(name, c));
  py::dict d;
  d["classes"] = r.classes;
  d["assigned"] = r.assigned;
  d["absent"] = r.absent;
  d["version"] = r.version;
  d["unchanged"] = r.unchanged;
  return d;
}

void PyDatabase::relabel(const std::string& classification, const std::string& mesh, const std::string& cls, bool create) {
  const Call call(*this);
  check(call.db().relabel(classification, mesh, cls, create));
}

std::size_t PyDatabase::remove(const std::vector<std::string>& names) {
  const Call call(*this);
  return take(call.db().remove(names));
}

py::dict PyDatabase::recompute(const std::string& classification, bool approx, std::size_t neighbors, int checks, const std::string& measure,
                   bool store_vertex_maps, unsigned threads, std::int64_t parameter_set, const std::string& index) {
  const Call call(*this);
  RecomputeOptions o;
  if (index == "ivfpq") o.ann.kind = AnnParams::Kind::ivfpq;
  else if (index != "kmeans") raise(Status(ErrorCode::invalid_argument, "index must be kmeans or ivfpq, not '" + index + "'"));
  o.classification = classification;
  o.approximate = approx;
  o.neighbors = neighbors;
  o.checks = checks;
  o.measure = measure_of(measure);
  o.store_vertex_maps = store_vertex_maps;
  o.threads = threads;
  o.parameter_set = parameter_set;
  Result<RecomputeReport> r = without_gil([&] { return call.db().recompute(o); });
  RecomputeReport rep = take(std::move(r));
  py::dict d;
  d["meshes"] = rep.meshes;
  d["pairs_computed"] = rep.pairs_computed;
  d["pairs_reused"] = rep.pairs_reused;
  d["scores"] = rep.scores;
  d["scores_written"] = rep.scores_written;
  d["unrankable"] = rep.unrankable;
  d["rows_ranked"] = rep.rows_ranked;
  d["rows_rescored"] = rep.rows_rescored;
  d["vertex_maps_written"] = rep.vertex_maps_written;
  d["scores_were_fresh"] = rep.scores_were_fresh;
  d["ann_built"] = rep.ann_built;
  d["ann_lists_searched"] = rep.ann_lists_searched;
  return d;
}

namespace {

py::list row_dicts(const std::vector<EvaluationRow>& rows) {
  py::list out;
  for (const EvaluationRow& row : rows) {
    py::dict d;
    d["method"] = selection_name(row.method);
    d["K"] = row.k;
    d["protocol"] = protocol_name(row.protocol);
    d["NN"] = 100 * row.mean.nearest_neighbor;
    d["FT"] = 100 * row.mean.first_tier;
    d["ST"] = 100 * row.mean.second_tier;
    d["E"] = 100 * row.mean.e_measure;
    d["DCG"] = 100 * row.mean.dcg;
    d["seeds"] = row.seeds;
    d["unmatched"] = row.unmatched;
    d["fallback"] = row.fallback;
    out.append(d);
  }
  return out;
}

py::dict statistic_dict(const PairedStatistic& s) {
  py::dict d;
  d["mean"] = 100 * s.mean;
  d["low"] = 100 * s.low;
  d["high"] = 100 * s.high;
  d["wins"] = s.wins;
  d["losses"] = s.losses;
  d["sign_p"] = s.sign_p;
  return d;
}

}  // namespace

EvaluationReport PyDatabase::run_evaluation(const std::vector<std::string>& methods, const std::vector<std::size_t>& ks,
                                            const std::string& protocol, const std::string& classification,
                                            std::size_t seeds, bool plain, bool against_plain, std::size_t resamples) {
  EvaluationOptions o;
  o.classification = classification;
  if (plain) o.settings = o.settings.as_plain();
  o.methods.clear();
  for (const std::string& m : methods) {
    Selection sel;
    if (!parse_selection(m, sel)) raise(Status(ErrorCode::invalid_argument, "unknown selection method '" + m + "'"));
    o.methods.push_back(sel);
  }
  o.ks = ks;
  if (!parse_protocols(protocol, o.protocols))
    raise(Status(ErrorCode::invalid_argument, "protocol must be strict, paper or both"));
  o.seeds = seeds;
  o.against_plain = against_plain;
  o.resamples = resamples;
  const Call call(*this);
  Result<EvaluationReport> r = without_gil([&] { return call.db().evaluate(o); });
  return take(std::move(r));
}

py::list PyDatabase::evaluate(const std::vector<std::string>& methods, const std::vector<std::size_t>& ks,
                              const std::string& protocol, const std::string& classification, std::size_t seeds, bool plain) {
  return row_dicts(run_evaluation(methods, ks, protocol, classification, seeds, plain, false, EvaluationOptions{}.resamples).rows);
}

py::dict PyDatabase::evaluation(const std::vector<std::string>& methods, const std::vector<std::size_t>& ks,
                                const std::string& protocol, const std::string& classification, std::size_t seeds, bool plain,
                                bool against_plain, std::size_t resamples) {
  const EvaluationReport rep = run_evaluation(methods, ks, protocol, classification, seeds, plain, against_plain, resamples);
  py::dict d;
  d["classification"] = rep.classification;
  d["meshes"] = rep.meshes;
  d["queries"] = rep.queries;
  d["skipped"] = rep.skipped;
  d["rows"] = row_dicts(rep.rows);
  d["plain_rows"] = row_dicts(rep.plain_rows);
  py::list comparisons;
  for (const EvaluationComparison& c : rep.comparisons) {
    py::dict x;
    x["comparison"] = c.label;
    x["NN"] = statistic_dict(c.paired.nearest_neighbor);
    x["FT"] = statistic_dict(c.paired.first_tier);
    x["ST"] = statistic_dict(c.paired.second_tier);
    x["E"] = statistic_dict(c.paired.e_measure);
    x["DCG"] = statistic_dict(c.paired.dcg);
    comparisons.append(x);
  }
  d["comparisons"] = comparisons;
  return d;
}

py::list PyDatabase::retrieve(const py::object& what, std::size_t k, std::size_t top, const std::string& classification,
                  bool allow_stale, bool plain) {
  RetrievalQuery q;
  if (plain) q.settings = q.settings.as_plain();
  q.k = k;
  q.top = top;
  q.classification = classification;
  q.allow_stale = allow_stale;
  std::optional<std::string> name;
  std::optional<Mesh> mesh;
  if (py::isinstance<py::str>(what)) {
    name = what.cast<std::string>();
  } else if (py::isinstance<py::tuple>(what) && py::len(what) == 2) {
    const py::tuple t = what.cast<py::tuple>();
    mesh = mesh_from(t[0], t[1]);
  } else {
    raise(Status(ErrorCode::invalid_argument, "retrieve: give a mesh name or (vertices, triangles)"));
  }
  const Call call(*this);
  Result<RetrievalReport> r = without_gil([&] { return name ? call.db().retrieve(*name, q) : call.db().retrieve(*mesh, "query", q); });
  RetrievalReport rep = take(std::move(r));
  py::list out;
  for (const RetrievalResult& x : rep.results) out.append(py::make_tuple(x.mesh, x.class_name, x.cost));
  return out;
}

}  // namespace distinct::python
