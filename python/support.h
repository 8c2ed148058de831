// The Python module's shared parts (python/: module.cpp binds, database*.cpp implement
// distinct.Database): errors as Python exceptions carrying the ErrorCode (distinct.Error and
// its subclasses, see __init__.py's docstring), and arrays crossing as numpy arrays copied
// once from the library's own.
#pragma once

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

namespace distinct::python {

// ---- Errors: one Python class per ErrorCode, all under distinct.Error. ----
struct Exceptions {
  PyObject* base = nullptr;
  PyObject* by_code[16] = {};
};

Exceptions& exceptions();

[[noreturn]] void raise(const Status& s);

void check(const Status& s);

Measure measure_of(const std::string& name);

py::array_t<double> vec3s(const std::vector<Vec3>& v);

// An array of what the caller passed, in its own dtype (a list becomes numpy's natural dtype),
// so that the dtype can be checked before anything is cast.
py::array as_array(const py::handle& x, const char* what);

// A Mesh from (vertices (n, 3), triangles (t, 3)) arrays of real numbers (integer triangles);
// other dtypes, bad shapes, non-finite values and out-of-range or negative indices are
// ValueErrors (via invalid_argument).
Mesh mesh_from(const py::handle& vertices, const py::handle& triangles);

py::tuple mesh_arrays(const Mesh& m);

py::dict frame_dict(const SurfaceFrame& f);

py::dict run_dict(const RunInfo& r);


template <typename T>
T take(Result<T>&& r) {
  if (!r.ok()) raise(r.status());
  return std::move(r).value();
}

// ---- Arrays. ----
template <typename T>
py::array_t<T> array(std::vector<T>&& v, std::vector<py::ssize_t> shape) {
  auto* owner = new std::vector<T>(std::move(v));
  py::capsule free_it(owner, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>(shape, owner->data(), free_it);  // no copy: numpy owns the vector
}

// Runs f() with the GIL released (the library's work: no Python object touched inside).
template <typename F>
auto without_gil(F&& f) {
  py::gil_scoped_release unlocked;
  return f();
}

}  // namespace distinct::python
