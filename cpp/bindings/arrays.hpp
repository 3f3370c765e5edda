// numpy <-> Eigen conversion for the bindings, with shape checks reported as ValueError.
#pragma once

#include <sstream>
#include <string>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "scape/types.hpp"

namespace scape::bindings {

namespace py = pybind11;
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

inline std::string shape_of(const py::array& a) {
  std::ostringstream out;
  out << "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) out << (i ? ", " : "") << a.shape(i);
  if (a.ndim() == 1) out << ",";
  out << ")";
  return out.str();
}

// A float64 C-contiguous view of obj; ValueError naming `what` when it is not numeric.
inline Array numeric(const py::handle& obj, const std::string& name, const std::string& what) {
  Array a = Array::ensure(obj);
  if (!a) {
    PyErr_Clear();
    throw py::value_error(name + " must be an array of numbers with shape " + what);
  }
  return a;
}

// A vector of exactly n entries (n >= 0), or of any size 1..kMaxDof when n < 0.
inline DofVec to_dof(const py::handle& obj, const std::string& name, int n = -1) {
  const std::string want = n >= 0 ? "(" + std::to_string(n) + ",)" : "(n,) with 1 <= n <= " + std::to_string(kMaxDof);
  Array a = numeric(obj, name, want);
  const bool ok = a.ndim() == 1 && (n >= 0 ? a.shape(0) == n : (a.shape(0) >= 1 && a.shape(0) <= kMaxDof));
  if (!ok) throw py::value_error(name + " must have shape " + want + ", got " + shape_of(a));
  DofVec v(a.shape(0));
  for (py::ssize_t i = 0; i < a.shape(0); ++i) v[i] = a.at(i);
  return v;
}

template <int N>
Eigen::Matrix<double, N, 1> to_vec(const py::handle& obj, const std::string& name) {
  const DofVec v = to_dof(obj, name, N);
  return v;
}

template <typename Derived>
py::array_t<double> from_vec(const Eigen::MatrixBase<Derived>& v) {
  py::array_t<double> out(v.size());
  auto m = out.mutable_unchecked<1>();
  for (Eigen::Index i = 0; i < v.size(); ++i) m(i) = v[i];
  return out;
}

}  // namespace scape::bindings
