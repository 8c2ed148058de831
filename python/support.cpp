// The Python module's shared parts: see support.h.
#include "support.h"

namespace distinct::python {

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

void check(const Status& s) {
  if (!s.ok()) raise(s);
}

Measure measure_of(const std::string& name) {
  Measure m;
  if (!parse_measure(name, m)) raise(Status(ErrorCode::invalid_argument, "unknown measure '" + name + "' (dcg, nn, ft, e)"));
  return m;
}

py::array_t<double> vec3s(const std::vector<Vec3>& v) {
  std::vector<double> out(v.size() * 3);
  for (std::size_t i = 0; i < v.size(); ++i)
    for (int c = 0; c < 3; ++c) out[i * 3 + c] = v[i][c];
  return array(std::move(out), {py::ssize_t(v.size()), 3});
}

py::array as_array(const py::handle& x, const char* what) {
  py::array a = py::array::ensure(x);
  if (!a) {
    PyErr_Clear();
    raise(Status(ErrorCode::invalid_argument, std::string(what) + " must be a numeric array"));
  }
  return a;
}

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

}  // namespace distinct::python
