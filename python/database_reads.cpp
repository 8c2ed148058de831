// distinct.Database, reads (see database.h): meshes, regions, descriptors, scores, vertex maps
// and read-only SQL, each a copy the caller owns.
#include "database.h"

namespace distinct::python {

void PyDatabase::close() {
  py::gil_scoped_release unlocked;  // waiting for a running call, and SQLite's close
  const std::lock_guard<std::mutex> lock(mu_);
  db_.reset();
  open_ = false;
}


py::list PyDatabase::meshes() {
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

py::tuple PyDatabase::mesh(const std::string& name) {
  const Call call(*this);
  StoredMesh m = take(call.db().mesh(name));
  py::tuple arrays = mesh_arrays(m.mesh);
  return py::make_tuple(arrays[0], arrays[1], frame_dict(m.frame));
}

py::dict PyDatabase::regions(const std::string& name, std::int64_t parameter_set) {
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

py::array_t<float> PyDatabase::descriptors(const std::string& name, std::optional<double> scale, std::int64_t parameter_set) {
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

py::tuple PyDatabase::scale_descriptors(double scale, std::int64_t parameter_set) {
  const Call call(*this);
  ScaleDescriptors s = take(call.db().scale_descriptors(scale, parameter_set));
  const py::ssize_t rows = py::ssize_t(s.region_ids.size()), n = py::ssize_t(s.dimension);
  const py::ssize_t meshes = py::ssize_t(s.mesh_ids.size());
  return py::make_tuple(array(std::move(s.values), {rows, n}), array(std::move(s.mesh_ids), {meshes}),
                        array(std::move(s.region_ids), {rows}));
}

ScoreQuery PyDatabase::score_query(double scale, const std::string& measure, const std::string& classification,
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

py::array_t<double> PyDatabase::region_scores(const std::string& name, double scale, const std::string& measure,
                                  const std::string& classification, bool allow_stale, const std::string& method,
                                  std::int64_t parameter_set) {
  const Call call(*this);
  RegionScores r = take(call.db().region_scores(name, score_query(scale, measure, classification, method, allow_stale, parameter_set)));
  std::vector<double> v(r.scores.size());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = r.scores[i] ? *r.scores[i] : std::nan("");
  return array(std::move(v), {py::ssize_t(r.scores.size())});
}

py::dict PyDatabase::run_of(const std::string& name, double scale, const std::string& measure, const std::string& classification,
                bool allow_stale, const std::string& method, std::int64_t parameter_set) {
  const Call call(*this);
  RegionScores r = take(call.db().region_scores(name, score_query(scale, measure, classification, method, allow_stale, parameter_set)));
  return run_dict(r.run);
}

py::tuple PyDatabase::score_range(double scale, double lower, double upper, const std::string& measure,
                      const std::string& classification, bool allow_stale, const std::string& method,
                      std::int64_t parameter_set) {
  const Call call(*this);
  ScoreRange r = take(call.db().score_range(score_query(scale, measure, classification, method, allow_stale, parameter_set),
                                       lower, upper));
  return py::make_tuple(r.lo, r.hi);
}

py::array_t<float> PyDatabase::vertex_map(const std::string& name, double scale, const std::string& measure,
                              const std::string& classification, bool allow_stale, const std::string& method,
                              std::int64_t parameter_set) {
  const Call call(*this);
  StoredVertexMap m = take(call.db().vertex_map(name, score_query(scale, measure, classification, method, allow_stale, parameter_set)));
  const py::ssize_t n = py::ssize_t(m.values.size());
  return array(std::move(m.values), {n});
}

py::list PyDatabase::query(const std::string& sql) {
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

}  // namespace distinct::python
