// The _armopt extension module: argument conversion (common.hpp), exception translation and the
// module definition. The API itself is bound in dynamics.cpp, planning.cpp and the control_*.cpp
// files (and the Ipopt lock in results.inc, beside the results' pickled states).
#include "common.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <functional>
#include <sstream>

#include "armopt/core/integrators.hpp"

namespace armopt::python {

namespace {

std::string typeName(py::handle obj) { return py::str(py::type::handle_of(obj).attr("__name__")); }

std::string shapeText(const py::array& a) {
  std::ostringstream s;
  s << '(';
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s << (i ? ", " : "") << a.shape(i);
  if (a.ndim() == 1) s << ',';
  s << ')';
  return s.str();
}

void requireFinite(const double* data, Eigen::Index count, const char* name) {
  for (Eigen::Index i = 0; i < count; ++i)
    if (!std::isfinite(data[i]))
      throw py::value_error(std::string(name) + ": entry " + std::to_string(i) + " is " +
                            (std::isnan(data[i]) ? "NaN" : "infinite") + "; every entry must be finite");
}

}  // namespace

Array toArray(py::handle obj, const char* name, const std::function<std::string()>& expected) {
  if (Array::check_(obj)) return py::reinterpret_borrow<Array>(obj);  // float64, C order: used in place
  auto refuse = [&] { throw py::type_error(std::string(name) + ": expected " + expected() + ", got " + typeName(obj)); };
  if (obj.is_none() || py::isinstance<py::str>(obj) || py::isinstance<py::bytes>(obj) || py::isinstance<py::dict>(obj))
    refuse();
  if (py::isinstance<py::array>(obj)) {
    // Only real numbers convert: complex, strings, objects, dates are refused, not cast.
    const char kind = py::reinterpret_borrow<py::array>(obj).dtype().kind();
    if (kind != 'f' && kind != 'i' && kind != 'u' && kind != 'b') refuse();
  }
  Array a = Array::ensure(obj);
  if (!a) refuse();
  return a;
}

Vec::Vec(py::handle obj, const char* name, Eigen::Index size, bool allow_nonfinite) {
  auto shape = [size] { return size >= 0 ? "(" + std::to_string(size) + ",)" : std::string("(n,)"); };
  Array a = toArray(obj, name, [&] { return "a 1-D float64 array of shape " + shape(); });
  if (a.ndim() != 1 || (size >= 0 && a.shape(0) != size))
    throw py::value_error(std::string(name) + ": expected shape " + shape() + ", got " + shapeText(a));
  data_ = a.data();
  size_ = a.shape(0);
  array_ = std::move(a);
  if (!allow_nonfinite) requireFinite(data_, size_, name);
}

Mat::Mat(py::handle obj, const char* name, Eigen::Index rows, Eigen::Index cols, bool allow_nonfinite) {
  auto shape = [rows, cols] {
    auto dim = [](Eigen::Index d, const char* any) { return d >= 0 ? std::to_string(d) : std::string(any); };
    return "(" + dim(rows, "m") + ", " + dim(cols, "n") + ")";
  };
  Array a = toArray(obj, name, [&] { return "a 2-D float64 array of shape " + shape(); });
  if (a.ndim() != 2 || (rows >= 0 && a.shape(0) != rows) || (cols >= 0 && a.shape(1) != cols))
    throw py::value_error(std::string(name) + ": expected shape " + shape() + ", got " + shapeText(a));
  data_ = a.data();
  rows_ = a.shape(0);
  cols_ = a.shape(1);
  array_ = std::move(a);
  if (!allow_nonfinite) requireFinite(data_, rows_ * cols_, name);
}

Eigen::VectorXd optionalVector(py::handle obj, const char* name, Eigen::Index size) {
  if (obj.is_none()) return {};
  return Vec(obj, name, size).vector();
}

Eigen::MatrixXd optionalMatrix(py::handle obj, const char* name, Eigen::Index rows, Eigen::Index cols) {
  if (obj.is_none()) return {};
  return Mat(obj, name, rows, cols).matrix();
}

bool isScalar(py::handle obj) {
  return PyNumber_Check(obj.ptr()) && !PySequence_Check(obj.ptr()) && !PyBool_Check(obj.ptr()) &&
         !py::isinstance<py::array>(obj);
}

py::array_t<double> copyVector(const Eigen::Ref<const Eigen::VectorXd>& v) {
  py::array_t<double> a(v.size());
  std::copy(v.data(), v.data() + v.size(), a.mutable_data());
  return a;
}

bool isPathLike(py::handle obj) {
  if (py::isinstance<py::str>(obj)) return true;
  static const py::handle path_like = py::object(py::module_::import("os").attr("PathLike")).release();
  return py::isinstance(obj, path_like);
}

std::string pathArgument(py::handle obj, const char* name) {
  if (!isPathLike(obj))
    throw py::type_error(std::string(name) + ": expected a path (str or os.PathLike), got " + typeName(obj));
  return py::str(py::module_::import("os").attr("fspath")(obj));
}

py::object jsonToPython(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

std::string pythonToJsonText(py::handle obj) {
  return py::str(py::module_::import("json").attr("dumps")(obj, py::arg("allow_nan") = false));
}

py::tuple pickleState(py::handle state, std::size_t fields, const char* type) {
  if (!py::isinstance<py::tuple>(state) || py::len(state) != fields)
    throw py::value_error(std::string(type) + ".__setstate__: expected the tuple of " + std::to_string(fields) +
                          " fields that __getstate__ makes");
  return py::reinterpret_borrow<py::tuple>(state);
}

ModelHandle::ModelHandle(dynamics::Model m)
    : model(std::make_shared<const dynamics::Model>(std::move(m))),
      data_(std::make_unique<dynamics::Data>(*model)) {}

}  // namespace armopt::python

PYBIND11_MODULE(_armopt, m) {
  namespace ap = armopt::python;
  m.doc() = "armopt's C++ libraries (python/armopt/__init__.py documents the package).";
  // IntegrationError (an integration that cannot finish) is a RuntimeError with the library's
  // message; std::invalid_argument becomes ValueError by pybind11's own translation.
  auto& integration_error =
      pybind11::register_exception<armopt::core::IntegrationError>(m, "IntegrationError", PyExc_RuntimeError);
  integration_error.attr("__doc__") =
      "An adaptive integration could not finish (too many steps, or the step size underflowed: a stiff, "
      "singular or diverging run); the message gives the time reached.";
  ap::bindDynamics(m);
  ap::bindPlanning(m);
  ap::bindControlDesign(m);
  ap::bindControlTracking(m);
  ap::bindControlTrack(m);
  ap::bindResults(m);
}
