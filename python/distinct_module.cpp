// The Python module over the library (issue 21): `import distinct`. A thin layer: every call
// goes to the C++ API of distinct/store.h, mesh.h, descriptor.h, and arrays cross as numpy
// arrays copied once from the library's own (which are themselves copied once from SQLite).
// Errors cross as Python exceptions carrying the ErrorCode (distinct.Error and its
// subclasses, see __init__.py's docstring); the GIL is released while the library works.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "distinct/classification.h"
#include "distinct/descriptor.h"
#include "distinct/evaluation.h"
#include "distinct/mesh.h"
#include "distinct/store.h"

namespace py = pybind11;
using namespace distinct;

namespace {

// ---- Errors: one Python class per ErrorCode, all under distinct.Error. ----
struct Exceptions {
  PyObject* base = nullptr;
  PyObject* by_code[16] = {};
};
Exceptions& exceptions() {
  static Exceptions e;
  return e;
}

[[noreturn]] void raise(const Status& s) {
  Exceptions& ex = exceptions();
  const int code = int(s.code());
  PyObject* type = code >= 0 && code < 16 && ex.by_code[code] ? ex.by_code[code] : ex.base;
  py::object instance = py::reinterpret_borrow<py::object>(type)(s.message());
  instance.attr("code") = error_code_name(s.code());
  PyErr_SetObject(type, instance.ptr());
  throw py::error_already_set();
}

template <typename T>
T take(Result<T>&& r) {
  if (!r.ok()) raise(r.status());
  return std::move(r).value();
}
void check(const Status& s) {
  if (!s.ok()) raise(s);
}

Measure measure_of(const std::string& name) {
  Measure m;
  if (!parse_measure(name, m)) raise(Status(ErrorCode::invalid_argument, "unknown measure '" + name + "' (dcg, nn, ft, e)"));
  return m;
}

// ---- Arrays. ----
template <typename T>
py::array_t<T> array(std::vector<T>&& v, std::vector<py::ssize_t> shape) {
  auto* owner = new std::vector<T>(std::move(v));
  py::capsule free_it(owner, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>(shape, owner->data(), free_it);  // no copy: numpy owns the vector
}

py::array_t<double> vec3s(const std::vector<Vec3>& v) {
  std::vector<double> out(v.size() * 3);
  for (std::size_t i = 0; i < v.size(); ++i)
    for (int c = 0; c < 3; ++c) out[i * 3 + c] = v[i][c];
  return array(std::move(out), {py::ssize_t(v.size()), 3});
}

// An array of what the caller passed, in its own dtype (a list becomes numpy's natural dtype),
// so that the dtype can be checked before anything is cast.
py::array as_array(const py::handle& x, const char* what) {
  py::array a = py::array::ensure(x);
  if (!a) {
    PyErr_Clear();
    raise(Status(ErrorCode::invalid_argument, std::string(what) + " must be a numeric array"));
  }
  return a;
}

// A Mesh from (vertices (n, 3), triangles (t, 3)) arrays of real numbers (integer triangles);
// other dtypes, bad shapes, non-finite values and out-of-range or negative indices are
// ValueErrors (via invalid_argument).
Mesh mesh_from(const py::handle& vertices, const py::handle& triangles) {
  const py::array va = as_array(vertices, "vertices"), ta = as_array(triangles, "triangles");
  // Real numbers only: complex parts, booleans, strings and objects are refused, not cast.
  const char vk = va.dtype().kind(), tk = ta.dtype().kind();
  if (vk != 'f' && vk != 'i' && vk != 'u')
    raise(Status(ErrorCode::invalid_argument, std::string("vertices must be real numbers (got dtype ") +
                                                  py::str(va.dtype()).cast<std::string>() + ")"));
  // An empty list has numpy's float dtype: let an empty mesh reach check_mesh's own error.
  if (tk != 'i' && tk != 'u' && !(tk == 'f' && ta.size() == 0))
    raise(Status(ErrorCode::invalid_argument, std::string("triangles must be integers (got dtype ") +
                                                  py::str(ta.dtype()).cast<std::string>() + ")"));
  // Real arrays cast to these always (ensure() returns an empty handle only when out of memory).
  const auto v = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(va);
  const auto t = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(ta);
  if (!v || !t) {
    PyErr_Clear();
    raise(Status(ErrorCode::invalid_argument, "vertices and triangles must be numeric arrays"));
  }
  if (v.ndim() != 2 || v.shape(1) != 3) raise(Status(ErrorCode::invalid_argument, "vertices must have shape (n, 3)"));
  if (t.ndim() != 2 || t.shape(1) != 3) raise(Status(ErrorCode::invalid_argument, "triangles must have shape (t, 3)"));
  Mesh m;
  m.vertices.resize(std::size_t(v.shape(0)));
  const double* pv = v.data();
  for (std::size_t i = 0; i < m.vertices.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const double x = pv[i * 3 + c];
      if (!std::isfinite(x) || std::fabs(x) > double(std::numeric_limits<float>::max()))
        raise(Status(ErrorCode::invalid_argument, "vertex " + std::to_string(i) + " is not finite (or not a float32)"));
      m.vertices[i][c] = float(x);
    }
  m.triangles.resize(std::size_t(t.shape(0)));
  const std::int64_t* pt = t.data();
  for (std::size_t i = 0; i < m.triangles.size(); ++i)
    for (int c = 0; c < 3; ++c) {
      const std::int64_t x = pt[i * 3 + c];
      if (x < 0 || std::size_t(x) >= m.vertices.size())
        raise(Status(ErrorCode::invalid_argument, "triangle " + std::to_string(i) + " has vertex index " + std::to_string(x) +
                                                      " out of range (" + std::to_string(m.vertices.size()) + " vertices)"));
      m.triangles[i][c] = std::uint32_t(x);
    }
  if (Status s = check_mesh(m); !s.ok()) raise(s);
  return m;
}

py::tuple mesh_arrays(const Mesh& m) {
  std::vector<std::int32_t> tri(m.triangles.size() * 3);
  for (std::size_t i = 0; i < m.triangles.size(); ++i)
    for (int c = 0; c < 3; ++c) tri[i * 3 + c] = std::int32_t(m.triangles[i][c]);
  return py::make_tuple(vec3s(m.vertices), array(std::move(tri), {py::ssize_t(m.triangles.size()), 3}));
}

py::dict frame_dict(const SurfaceFrame& f) {
  py::dict d;
  d["centre"] = py::make_tuple(f.centre[0], f.centre[1], f.centre[2]);
  d["radius_max"] = f.radius_max;
  d["radius_rms"] = f.radius_rms;
  d["area"] = f.area;
  return d;
}

py::dict run_dict(const RunInfo& r) {
  py::dict d;
  d["run_id"] = r.run_id;
  d["classification"] = r.classification;
  d["measure"] = r.measure;
  d["method"] = r.method;
  d["neighbors"] = r.neighbors;
  d["computed_at"] = r.computed_at;
  d["sigma"] = r.sigma;
  d["state"] = r.state;
  d["fresh"] = r.fresh;
  return d;
}

// ---- The database. ----
// One Python object may be shared by threads while Database is not thread-safe, so calls on
// one object run one at a time: each takes the object's mutex, waiting for it with the GIL
// released (the thread that holds the mutex may need the GIL to finish), and checks that the
// database is open while holding both, before any work without the GIL. Python-side
// conversions that may run user code (os.fspath, numpy's __array__) happen before the mutex
// is taken, so nothing under it can call back into this object. close() takes the mutex too:
// it waits for a running call, and a call after it raises InvalidArgumentError.
class PyDatabase {
 public:
  explicit PyDatabase(std::unique_ptr<Database> db) : db_(std::move(db)) {}

  // Holds the object's mutex for one call; `db` is the open database (raises if closed).
  class Call {
   public:
    explicit Call(PyDatabase& self) : lock_(self.mu_, std::defer_lock) {
      {
        py::gil_scoped_release unlocked;
        lock_.lock();
      }
      if (!self.db_) raise(Status(ErrorCode::invalid_argument, "the database is closed"));
      db_ = self.db_.get();
    }
    Database& db() const { return *db_; }

   private:
    std::unique_lock<std::mutex> lock_;
    Database* db_ = nullptr;
  };

  void close() {
    py::gil_scoped_release unlocked;  // waiting for a running call, and SQLite's close
    const std::lock_guard<std::mutex> lock(mu_);
    db_.reset();
    open_ = false;
  }
  bool closed() const { return !open_; }
  std::string path() { return Call(*this).db().path(); }

  py::list meshes() {
    const Call call(*this);
    py::list out;
    for (const MeshRow& m : take(call.db().meshes())) {
      py::dict d;
      d["id"] = m.id;
      d["name"] = m.name;
      d["source_path"] = m.source_path;
      d["format"] = m.format;
      d["content_hash"] = m.content_hash;
      d["vertices"] = m.vertices;
      d["triangles"] = m.triangles;
      d["radius_max"] = m.radius_max;
      d["regions"] = m.regions;
      out.append(d);
    }
    return out;
  }

  py::tuple mesh(const std::string& name) {
    const Call call(*this);
    StoredMesh m = take(call.db().mesh(name));
    py::tuple arrays = mesh_arrays(m.mesh);
    return py::make_tuple(arrays[0], arrays[1], frame_dict(m.frame));
  }

  py::dict regions(const std::string& name, std::int64_t parameter_set) {
    const Call call(*this);
    StoredRegions r = take(call.db().regions(name, parameter_set));
    py::dict d;
    d["region_ids"] = array(std::move(r.region_ids), {py::ssize_t(r.centres.size())});
    d["centres"] = vec3s(r.centres);
    d["normals"] = vec3s(r.normals);
    d["scales"] = r.scales;
    d["fresh"] = r.fresh;
    d["parameter_set"] = r.parameter_set_id;
    return d;
  }

  py::array_t<float> descriptors(const std::string& name, std::optional<double> scale, std::int64_t parameter_set) {
    const Call call(*this);
    StoredDescriptors d;
    if (scale) {
      // The scale's index in the parameter set, as the C++ API takes it.
      StoredRegions r = take(call.db().regions(name, parameter_set));
      std::optional<std::size_t> idx;
      for (std::size_t i = 0; i < r.scales.size(); ++i)
        if (std::fabs(r.scales[i] - *scale) < 1e-9) idx = i;
      if (!idx) raise(Status(ErrorCode::invalid_argument, "scale " + std::to_string(*scale) + " is not a scale of the parameter set"));
      d = take(call.db().descriptors(name, parameter_set, *idx));
    } else {
      d = take(call.db().descriptors(name, parameter_set));
    }
    const py::ssize_t s = py::ssize_t(d.scale_indices.size()), p = py::ssize_t(d.points), n = py::ssize_t(d.dimension);
    return array(std::move(d.values), {s, p, n});
  }

  py::tuple scale_descriptors(double scale, std::int64_t parameter_set) {
    const Call call(*this);
    ScaleDescriptors s = take(call.db().scale_descriptors(scale, parameter_set));
    const py::ssize_t rows = py::ssize_t(s.region_ids.size()), n = py::ssize_t(s.dimension);
    const py::ssize_t meshes = py::ssize_t(s.mesh_ids.size());
    return py::make_tuple(array(std::move(s.values), {rows, n}), array(std::move(s.mesh_ids), {meshes}),
                          array(std::move(s.region_ids), {rows}));
  }

  static ScoreQuery score_query(double scale, const std::string& measure, const std::string& classification,
                                const std::string& method, bool allow_stale, std::int64_t parameter_set) {
    ScoreQuery q;
    q.scale = scale;
    q.measure = measure_of(measure);
    q.classification = classification;
    q.method = method;
    q.allow_stale = allow_stale;
    q.parameter_set = parameter_set;
    return q;
  }

  py::array_t<double> region_scores(const std::string& name, double scale, const std::string& measure,
                                    const std::string& classification, bool allow_stale, const std::string& method,
                                    std::int64_t parameter_set) {
    const Call call(*this);
    RegionScores r = take(call.db().region_scores(name, score_query(scale, measure, classification, method, allow_stale, parameter_set)));
    std::vector<double> v(r.scores.size());
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = r.scores[i] ? *r.scores[i] : std::nan("");
    return array(std::move(v), {py::ssize_t(r.scores.size())});
  }

  py::dict run_of(const std::string& name, double scale, const std::string& measure, const std::string& classification,
                  bool allow_stale, const std::string& method, std::int64_t parameter_set) {
    const Call call(*this);
    RegionScores r = take(call.db().region_scores(name, score_query(scale, measure, classification, method, allow_stale, parameter_set)));
    return run_dict(r.run);
  }

  py::tuple score_range(double scale, double lower, double upper, const std::string& measure,
                        const std::string& classification, bool allow_stale, const std::string& method,
                        std::int64_t parameter_set) {
    const Call call(*this);
    ScoreRange r = take(call.db().score_range(score_query(scale, measure, classification, method, allow_stale, parameter_set),
                                         lower, upper));
    return py::make_tuple(r.lo, r.hi);
  }

  py::array_t<float> vertex_map(const std::string& name, double scale, const std::string& measure,
                                const std::string& classification, bool allow_stale, const std::string& method,
                                std::int64_t parameter_set) {
    const Call call(*this);
    StoredVertexMap m = take(call.db().vertex_map(name, score_query(scale, measure, classification, method, allow_stale, parameter_set)));
    const py::ssize_t n = py::ssize_t(m.values.size());
    return array(std::move(m.values), {n});
  }

  py::list query(const std::string& sql) {
    const Call call(*this);
    QueryResult r = take(call.db().query(sql));
    py::list rows;
    for (const auto& row : r.rows) {
      py::tuple t(row.size());
      for (std::size_t i = 0; i < row.size(); ++i) {
        const QueryResult::Value& v = row[i];
        switch (v.type) {
          case QueryResult::Type::null: t[i] = py::none(); break;
          case QueryResult::Type::integer: t[i] = py::int_(v.integer); break;
          case QueryResult::Type::real: t[i] = py::float_(v.real); break;
          case QueryResult::Type::text: t[i] = py::str(v.text); break;
          case QueryResult::Type::blob:
            t[i] = py::bytes(reinterpret_cast<const char*>(v.bytes.data()), v.bytes.size());
            break;
        }
      }
      rows.append(t);
    }
    return rows;
  }

  py::dict ingest(const std::vector<std::string>& paths, std::optional<std::uint32_t> points, std::optional<std::uint64_t> seed,
                  std::optional<std::vector<double>> scales, unsigned threads, const std::string& projection) {
    IngestOptions o;
    o.points = points;
    o.seed = seed;
    o.scales = scales;
    o.threads = threads;
    if (!projection.empty()) o.hsd.projection = std::make_shared<const Projection>(take(read_projection(projection)));
    const Call call(*this);
    Result<IngestReport> r = [&] {
      py::gil_scoped_release unlocked;
      return call.db().ingest(paths, o);
    }();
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
  py::dict learn_projection(const std::string& out, const std::string& classification, std::size_t samples, double ridge,
                            std::size_t rank, std::uint64_t seed, unsigned threads) {
    const Call call(*this);
    ProjectionLearning o;
    o.samples = samples;
    o.ridge = ridge;
    o.rank = rank;
    o.seed = seed;
    o.threads = threads;
    Result<LearnedProjection> r = [&] {
      py::gil_scoped_release unlocked;
      return call.db().learn_projection(classification, 0, o);
    }();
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
  py::dict projection_use(const std::string& classification, std::int64_t parameter_set) {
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


  py::dict classify(const std::string& name, const py::object& source) {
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

  void relabel(const std::string& classification, const std::string& mesh, const std::string& cls, bool create) {
    const Call call(*this);
    check(call.db().relabel(classification, mesh, cls, create));
  }

  std::size_t remove(const std::vector<std::string>& names) {
    const Call call(*this);
    return take(call.db().remove(names));
  }

  py::dict recompute(const std::string& classification, bool approx, std::size_t neighbors, int checks, const std::string& measure,
                     bool store_vertex_maps, unsigned threads, std::int64_t parameter_set) {
    const Call call(*this);
    RecomputeOptions o;
    o.classification = classification;
    o.approximate = approx;
    o.neighbors = neighbors;
    o.checks = checks;
    o.measure = measure_of(measure);
    o.store_vertex_maps = store_vertex_maps;
    o.threads = threads;
    o.parameter_set = parameter_set;
    Result<RecomputeReport> r = [&] {
      py::gil_scoped_release unlocked;
      return call.db().recompute(o);
    }();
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
    d["ann_lists_searched"] = rep.ann_lists_searched;
    return d;
  }

  // Leave-one-out retrieval (`distinct eval`), with eval's defaults: the rows of `eval --json`
  // (statistics in percent, unrounded).
  py::list evaluate(const std::vector<std::string>& methods, const std::vector<std::size_t>& ks, const std::string& protocol,
                    const std::string& classification, std::size_t seeds, bool plain) {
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
    o.protocols.clear();
    if (protocol != "strict" && protocol != "paper" && protocol != "both")
      raise(Status(ErrorCode::invalid_argument, "protocol must be strict, paper or both"));
    if (protocol != "paper") o.protocols.push_back(Protocol::strict);
    if (protocol != "strict") o.protocols.push_back(Protocol::paper);
    o.seeds = seeds;
    const Call call(*this);
    Result<EvaluationReport> r = [&] {
      py::gil_scoped_release unlocked;
      return call.db().evaluate(o);
    }();
    EvaluationReport rep = take(std::move(r));
    py::list out;
    for (const EvaluationRow& row : rep.rows) {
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

  py::list retrieve(const py::object& what, std::size_t k, std::size_t top, const std::string& classification,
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
    Result<RetrievalReport> r = [&] {
      py::gil_scoped_release unlocked;
      return name ? call.db().retrieve(*name, q) : call.db().retrieve(*mesh, "query", q);
    }();
    RetrievalReport rep = take(std::move(r));
    py::list out;
    for (const RetrievalResult& x : rep.results) out.append(py::make_tuple(x.mesh, x.class_name, x.cost));
    return out;
  }

 private:
  std::mutex mu_;
  std::unique_ptr<Database> db_;  // empty once closed (read and reset only under mu_)
  std::atomic<bool> open_{true};
};

}  // namespace

PYBIND11_MODULE(_distinct, m) {
  m.doc() = "distinct: distinctive regions of 3D surfaces (Shilane & Funkhouser, ACM TOG 2007)";

  // Exceptions: Error(Exception) with .code; subclasses also derive from the built-in a
  // Python user expects (ValueError for bad arguments and inputs, OSError for files).
  Exceptions& ex = exceptions();
  ex.base = PyErr_NewExceptionWithDoc("distinct.Error", "A distinct error; .code names the ErrorCode", PyExc_Exception, nullptr);
  auto sub = [&](ErrorCode code, const char* name, PyObject* builtin) {
    py::tuple bases = builtin ? py::make_tuple(py::handle(ex.base), py::handle(builtin)) : py::make_tuple(py::handle(ex.base));
    PyObject* type = PyErr_NewException((std::string("distinct.") + name).c_str(), bases.ptr(), nullptr);
    ex.by_code[int(code)] = type;
    m.add_object(name, py::handle(type));
  };
  m.add_object("Error", py::handle(ex.base));
  sub(ErrorCode::invalid_argument, "InvalidArgumentError", PyExc_ValueError);
  sub(ErrorCode::parse_error, "ParseError", PyExc_ValueError);
  sub(ErrorCode::not_found, "NotFoundError", PyExc_FileNotFoundError);
  sub(ErrorCode::io_error, "IOError", PyExc_OSError);
  sub(ErrorCode::corruption, "CorruptionError", nullptr);
  sub(ErrorCode::not_supported, "NotSupportedError", nullptr);
  sub(ErrorCode::resource_limit, "ResourceLimitError", nullptr);
  sub(ErrorCode::internal, "InternalError", nullptr);
  sub(ErrorCode::stale, "StaleError", nullptr);

  m.def(
      "open",
      [](const std::string& path, bool create, bool read_only) {
        OpenOptions o;
        o.create = create;
        o.read_only = read_only;
        return std::make_unique<PyDatabase>(take(Database::open(path, o)));
      },
      py::arg("path"), py::arg("create") = false, py::arg("read_only") = false,
      "Opens (create=True: creates) a distinct database.");

  m.def(
      "read_mesh",
      [](const std::string& path) {
        Result<Mesh> r = [&] {
          py::gil_scoped_release unlocked;
          return read_mesh(path);
        }();
        return mesh_arrays(take(std::move(r)));
      },
      py::arg("path"), "Reads an OBJ, OFF or PLY file: (vertices (n, 3) float64, triangles (t, 3) int32).");

  m.def(
      "describe",
      [](const py::object& vertices, const py::object& triangles, std::uint32_t points, std::uint64_t seed,
         std::vector<double> scales) {
        const Mesh mesh = mesh_from(vertices, triangles);
        Result<MeshDescriptors> r = Status(ErrorCode::internal, "unset");
        {
          py::gil_scoped_release unlocked;
          Result<std::shared_ptr<HarmonicShapeDescriptor>> hsd = HarmonicShapeDescriptor::create(HsdOptions{});
          if (!hsd.ok()) {
            r = hsd.status();
          } else {
            DescribeOptions o;
            o.sampling.count = points;
            o.sampling.seed = seed;
            o.scales = scales;
            r = describe_mesh(mesh, **hsd, o);
          }
        }
        MeshDescriptors d = take(std::move(r));
        std::vector<Vec3> centres(d.points.size()), normals(d.points.size());
        for (std::size_t i = 0; i < d.points.size(); ++i) {
          centres[i] = d.points[i].position;
          normals[i] = d.points[i].normal;
        }
        const py::ssize_t s = py::ssize_t(d.scales.size()), p = py::ssize_t(d.points.size()), n = py::ssize_t(d.info.dimension);
        py::dict out;
        out["centres"] = vec3s(centres);
        out["normals"] = vec3s(normals);
        out["scales"] = d.scales;
        out["frame"] = frame_dict(d.frame);
        out["descriptors"] = array(std::move(d.values), {s, p, n});
        return out;
      },
      py::arg("vertices"), py::arg("triangles"), py::arg("points") = 128, py::arg("seed") = 1,
      py::arg("scales") = std::vector<double>{0.25, 0.5, 1.0, 2.0},
      "Region descriptors of one mesh, as `distinct describe` computes them: a dict with centres, normals, "
      "scales, frame and descriptors (scales, points, 512) float32.");

  py::class_<PyDatabase>(m, "Database")
      .def_property_readonly("path", &PyDatabase::path)
      .def_property_readonly("closed", &PyDatabase::closed)
      .def("close", &PyDatabase::close)
      .def("__enter__", [](PyDatabase& d) -> PyDatabase& { return d; }, py::return_value_policy::reference)
      .def("__exit__", [](PyDatabase& d, const py::args&) { d.close(); })
      .def("meshes", &PyDatabase::meshes, "One dict per mesh: id, name, source_path, format, vertices, triangles, ...")
      .def("mesh", &PyDatabase::mesh, py::arg("name"), "(vertices (n, 3) float64, triangles (t, 3) int32, frame dict)")
      .def("regions", &PyDatabase::regions, py::arg("name"), py::arg("parameter_set") = 0)
      .def("descriptors", &PyDatabase::descriptors, py::arg("name"), py::arg("scale") = py::none(), py::arg("parameter_set") = 0,
           "(scales, points, 512) float32: every scale, or the one given")
      .def("scale_descriptors", &PyDatabase::scale_descriptors, py::arg("scale"), py::arg("parameter_set") = 0,
           "(values (rows, 512) float32, mesh_ids, region_ids) of every fresh mesh at one scale")
      .def("region_scores", &PyDatabase::region_scores, py::arg("name"), py::arg("scale") = 1.0, py::arg("measure") = "dcg",
           py::arg("classification") = "", py::arg("allow_stale") = false, py::arg("method") = "", py::arg("parameter_set") = 0,
           "Distinction per region (by point index), NaN where it cannot be ranked; StaleError unless allow_stale")
      .def("run", &PyDatabase::run_of, py::arg("name"), py::arg("scale") = 1.0, py::arg("measure") = "dcg",
           py::arg("classification") = "", py::arg("allow_stale") = false, py::arg("method") = "", py::arg("parameter_set") = 0,
           "The run region_scores reads, as a dict (method, state, fresh, ...)")
      .def("score_range", &PyDatabase::score_range, py::arg("scale") = 1.0, py::arg("lower") = 0.05, py::arg("upper") = 0.95,
           py::arg("measure") = "dcg", py::arg("classification") = "", py::arg("allow_stale") = false, py::arg("method") = "",
           py::arg("parameter_set") = 0,
           "(lo, hi): quantiles of every region score of the run at that scale (the pictures' shared colour range)")
      .def("vertex_map", &PyDatabase::vertex_map, py::arg("name"), py::arg("scale") = 1.0, py::arg("measure") = "dcg",
           py::arg("classification") = "", py::arg("allow_stale") = false, py::arg("method") = "", py::arg("parameter_set") = 0,
           "Distinction per vertex (float32), NaN where no region is near")
      .def("query", &PyDatabase::query, py::arg("sql"), "Rows of one read-only SQL statement (blobs as bytes)")
      .def("ingest", &PyDatabase::ingest, py::arg("paths"), py::arg("points") = py::none(), py::arg("seed") = py::none(),
           py::arg("scales") = py::none(), py::arg("threads") = 2, py::arg("projection") = "",
           "projection: a file of `learn_projection` (learned on another database, or on these meshes in another store for queries from outside), applied to every descriptor")
      .def("learn_projection", &PyDatabase::learn_projection, py::arg("out"), py::arg("classification") = "",
           py::arg("samples") = ProjectionLearning{}.samples, py::arg("ridge") = ProjectionLearning{}.ridge,
           py::arg("rank") = ProjectionLearning{}.rank, py::arg("seed") = 1, py::arg("threads") = 2,
           "A descriptor metric learned from this database's classes, written to `out` (as `distinct learn-projection`): "
           "{input, output, pairs, id, trained_on} (trained_on: how many meshes' labels it was learned on, named in the file)")
      .def("projection_use", &PyDatabase::projection_use, py::arg("classification") = "", py::arg("parameter_set") = 0,
           "The learned map the descriptors are mapped by and what it saw: {id (None: not mapped), provenance (the map "
           "names its training meshes), trained_meshes, members (the classification's meshes with descriptors: "
           "evaluate's queries), members_trained (of them, those the map was learned on)}")
      .def("classify", &PyDatabase::classify, py::arg("name"), py::arg("classes"),
           "A classification from a dict (mesh name -> class name) or a .cla path")
      .def("relabel", &PyDatabase::relabel, py::arg("classification"), py::arg("mesh"), py::arg("class_name"),
           py::arg("create") = false)
      .def("remove", &PyDatabase::remove, py::arg("names"))
      .def("recompute", &PyDatabase::recompute, py::arg("classification") = "", py::arg("approx") = false,
           py::arg("neighbors") = 256, py::arg("checks") = 1024, py::arg("measure") = "dcg", py::arg("store_vertex_maps") = false,
           py::arg("threads") = 2, py::arg("parameter_set") = 0)
      .def("evaluate", &PyDatabase::evaluate,
           py::arg("methods") = std::vector<std::string>{"distinction", "random", "likelihood", "saliency", "centroid", "oracle"},
           py::arg("k") = std::vector<std::size_t>{1, 3}, py::arg("protocol") = "both", py::arg("classification") = "",
           py::arg("seeds") = 1, py::arg("plain") = false,
           "Leave-one-out retrieval, the rows of `distinct eval --json` (statistics in percent; plain: the paper's "
           "matching alone, as `distinct eval --plain`)")
      .def("retrieve", &PyDatabase::retrieve, py::arg("query"), py::arg("k") = 3, py::arg("top") = 10,
           py::arg("classification") = "", py::arg("allow_stale") = false, py::arg("plain") = false,
           "The database ranked for a mesh name or (vertices, triangles): [(mesh, class, cost)], as `distinct query` "
           "(allow_stale: rank by a stale distinction run, as `distinct query --allow-stale`; plain: the paper's "
           "matching alone, as `distinct query --plain`)");
}
