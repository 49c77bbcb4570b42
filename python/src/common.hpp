// Shared by the binding units of the _armopt module (python/src/*.cpp): argument conversion from
// NumPy with the checks the Python API promises (python/armopt/__init__.py), the Model handle
// that carries a workspace, and the binders each unit defines.
//
// Arguments: a vector is a 1-D float64 array or anything numpy.asarray turns into one (a list of
// numbers); a matrix is 2-D. A float64 C-contiguous array is mapped, never copied. A value numpy
// cannot turn into float64 numbers (a string, a dict, None, complex numbers) raises TypeError; a
// wrong shape or a NaN/Inf raises ValueError naming the argument and the expected shape. No
// broadcasting: a (3, 1) array is not a vector of 3.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include <functional>
#include <memory>
#include <string>

#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/model.hpp"

namespace armopt::python {

namespace py = pybind11;
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Array = py::array_t<double, py::array::c_style | py::array::forcecast>;

// obj as a float64 C-contiguous array (the array itself when it already is one); TypeError naming
// `name` when numpy cannot make float64 numbers of it.
Array toArray(py::handle obj, const char* name, const std::function<std::string()>& expected);

// A 1-D vector argument of `size` entries (-1: any size), finite unless allow_nonfinite.
class Vec {
 public:
  Vec(py::handle obj, const char* name, Eigen::Index size = -1, bool allow_nonfinite = false);
  Eigen::Map<const Eigen::VectorXd> map() const { return {data_, size_}; }
  Eigen::VectorXd vector() const { return map(); }
  Eigen::Index size() const { return size_; }

 private:
  py::object array_;  // keeps the data alive (a null handle until set: no empty array is made)
  const double* data_ = nullptr;
  Eigen::Index size_ = 0;
};

// A 2-D matrix argument of rows x cols (-1: any), finite unless allow_nonfinite.
class Mat {
 public:
  Mat(py::handle obj, const char* name, Eigen::Index rows = -1, Eigen::Index cols = -1,
      bool allow_nonfinite = false);
  Eigen::Map<const RowMatrixXd> map() const { return {data_, rows_, cols_}; }
  Eigen::MatrixXd matrix() const { return map(); }
  Eigen::Index rows() const { return rows_; }
  Eigen::Index cols() const { return cols_; }

 private:
  py::object array_;
  const double* data_ = nullptr;
  Eigen::Index rows_ = 0, cols_ = 0;
};

// Optional arguments: None -> empty vector / matrix.
Eigen::VectorXd optionalVector(py::handle obj, const char* name, Eigen::Index size = -1);
Eigen::MatrixXd optionalMatrix(py::handle obj, const char* name, Eigen::Index rows = -1, Eigen::Index cols = -1);

// A number (Python or NumPy scalar, not a bool), as opposed to a sequence or an array.
bool isScalar(py::handle obj);

// A copy of a vector as a new 1-D array.
py::array_t<double> copyVector(const Eigen::Ref<const Eigen::VectorXd>& v);

// A str or os.PathLike as a path string; TypeError otherwise.
std::string pathArgument(py::handle obj, const char* name);
bool isPathLike(py::handle obj);

// nlohmann::json <-> Python objects through Python's json module (exact for doubles: both print
// and read the shortest round-trip form).
py::object jsonToPython(const nlohmann::json& j);
std::string pythonToJsonText(py::handle obj);

// The model as Python sees it: immutable, shared by the objects made from it (a DifferentiableStep
// keeps a reference to its Model), with one workspace for the fast calls. The workspace is used
// only while the GIL is held and with no Python code run in between (every Python object of a
// call is made before or after: python/src/dynamics.cpp), so calls from several Python threads
// never share it at once.
struct ModelHandle {
  explicit ModelHandle(dynamics::Model m);
  std::shared_ptr<const dynamics::Model> model;
  dynamics::Data& data() const { return *data_; }

 private:
  std::unique_ptr<dynamics::Data> data_;
};
using ModelPtr = std::shared_ptr<ModelHandle>;

// Pickling (py::pickle): objects travel as a tuple of their fields, for copy.deepcopy and for
// multiprocessing workers of the same armopt (no format promise across versions). The tuple a
// __setstate__ gets is checked for its type and length: a foreign state raises ValueError.
py::tuple pickleState(py::handle state, std::size_t fields, const char* type);

// Binders, one per file (module.cpp calls them in this order).
void bindDynamics(py::module_& m);
void bindPlanning(py::module_& m);
void bindControlDesign(py::module_& m);
void bindControlTracking(py::module_& m);
void bindControlTrack(py::module_& m);
void bindResults(py::module_& m);

}  // namespace armopt::python
