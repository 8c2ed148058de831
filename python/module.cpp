// The Python module over the library (issue 21): `import distinct`. A thin layer: every call
// goes to the C++ API of distinct/store.h, mesh.h, descriptor.h, and arrays cross as numpy
// arrays copied once from the library's own (which are themselves copied once from SQLite).
// Errors cross as Python exceptions carrying the ErrorCode (distinct.Error and its
// subclasses, see __init__.py's docstring); the GIL is released while the library works.
#include "database.h"

using namespace distinct;
using namespace distinct::python;

namespace {

// evaluate()'s defaults, EvaluationOptions{}'s, by name.
std::vector<std::string> default_methods() {
  std::vector<std::string> out;
  for (Selection m : EvaluationOptions{}.methods) out.push_back(selection_name(m));
  return out;
}
std::string default_protocol() {
  const std::vector<Protocol> p = EvaluationOptions{}.protocols;
  return p.size() == 2 ? "both" : protocol_name(p.front());
}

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
        Result<Mesh> r = without_gil([&] { return read_mesh(path); });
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
      py::arg("vertices"), py::arg("triangles"), py::arg("points") = SamplingOptions{}.count,
      py::arg("seed") = SamplingOptions{}.seed, py::arg("scales") = DescribeOptions{}.scales,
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
      .def("region_scores", &PyDatabase::region_scores, py::arg("name"), py::arg("scale") = ScoreQuery{}.scale, py::arg("measure") = measure_name(ScoreQuery{}.measure),
           py::arg("classification") = "", py::arg("allow_stale") = false, py::arg("method") = "", py::arg("parameter_set") = 0,
           "Distinction per region (by point index), NaN where it cannot be ranked; StaleError unless allow_stale")
      .def("run", &PyDatabase::run_of, py::arg("name"), py::arg("scale") = ScoreQuery{}.scale, py::arg("measure") = measure_name(ScoreQuery{}.measure),
           py::arg("classification") = "", py::arg("allow_stale") = false, py::arg("method") = "", py::arg("parameter_set") = 0,
           "The run region_scores reads, as a dict (method, state, fresh, ...)")
      .def("score_range", &PyDatabase::score_range, py::arg("scale") = ScoreQuery{}.scale, py::arg("lower") = kScoreRangeLower, py::arg("upper") = kScoreRangeUpper,
           py::arg("measure") = measure_name(ScoreQuery{}.measure), py::arg("classification") = "", py::arg("allow_stale") = false, py::arg("method") = "",
           py::arg("parameter_set") = 0,
           "(lo, hi): quantiles of every region score of the run at that scale (the pictures' shared colour range)")
      .def("vertex_map", &PyDatabase::vertex_map, py::arg("name"), py::arg("scale") = ScoreQuery{}.scale, py::arg("measure") = measure_name(ScoreQuery{}.measure),
           py::arg("classification") = "", py::arg("allow_stale") = false, py::arg("method") = "", py::arg("parameter_set") = 0,
           "Distinction per vertex (float32), NaN where no region is near")
      .def("query", &PyDatabase::query, py::arg("sql"), "Rows of one read-only SQL statement (blobs as bytes)")
      .def("ingest", &PyDatabase::ingest, py::arg("paths"), py::arg("points") = py::none(), py::arg("seed") = py::none(),
           py::arg("scales") = py::none(), py::arg("threads") = IngestOptions{}.threads, py::arg("projection") = "",
           "projection: a file of `learn_projection` (learned on another database, or on these meshes in another store for queries from outside), applied to every descriptor")
      .def("learn_projection", &PyDatabase::learn_projection, py::arg("out"), py::arg("classification") = "",
           py::arg("samples") = ProjectionLearning{}.samples, py::arg("ridge") = ProjectionLearning{}.ridge,
           py::arg("rank") = ProjectionLearning{}.rank, py::arg("seed") = ProjectionLearning{}.seed,
           py::arg("threads") = ProjectionLearning{}.threads,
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
           py::arg("neighbors") = RecomputeOptions{}.neighbors, py::arg("checks") = RecomputeOptions{}.checks,
           py::arg("measure") = measure_name(RecomputeOptions{}.measure),
           py::arg("store_vertex_maps") = RecomputeOptions{}.store_vertex_maps, py::arg("threads") = RecomputeOptions{}.threads,
           py::arg("parameter_set") = 0, py::arg("index") = "kmeans")
      .def("evaluate", &PyDatabase::evaluate,
           py::arg("methods") = default_methods(), py::arg("k") = EvaluationOptions{}.ks,
           py::arg("protocol") = default_protocol(), py::arg("classification") = "", py::arg("seeds") = EvaluationOptions{}.seeds,
           py::arg("plain") = false,
           "Leave-one-out retrieval, the rows of `distinct eval --json` (statistics in percent; plain: the paper's "
           "matching alone, as `distinct eval --plain`)")
      .def("evaluation", &PyDatabase::evaluation, py::arg("methods") = default_methods(), py::arg("k") = EvaluationOptions{}.ks,
           py::arg("protocol") = default_protocol(), py::arg("classification") = "", py::arg("seeds") = EvaluationOptions{}.seeds,
           py::arg("plain") = false, py::arg("against_plain") = false, py::arg("resamples") = EvaluationOptions{}.resamples,
           "The whole evaluation, as `distinct eval` prints it: {rows, plain_rows (against_plain), comparisons: "
           "[{comparison, NN, FT, ST, E, DCG: {mean, low, high, wins, losses, sign_p}}] (paired over the queries, "
           "statistics in percent), classification, meshes, queries, skipped}")
      .def("retrieve", &PyDatabase::retrieve, py::arg("query"), py::arg("k") = RetrievalQuery{}.k,
           py::arg("top") = RetrievalQuery{}.top,
           py::arg("classification") = "", py::arg("allow_stale") = false, py::arg("plain") = false,
           "The database ranked for a mesh name or (vertices, triangles): [(mesh, class, cost)], as `distinct query` "
           "(allow_stale: rank by a stale distinction run, as `distinct query --allow-stale`; plain: the paper's "
           "matching alone, as `distinct query --plain`)");
}
