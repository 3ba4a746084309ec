// Shared by every source file of solvers._native: array arguments, shape checks, results.
//
// Each concept file (model.cpp, linalg.cpp, gpm.cpp, qp_line.cpp, diagnostics.cpp, ...) defines
// one `void register_<concept>(pybind11::module_& m)`; module.cpp holds PYBIND11_MODULE and calls
// them. Every function checks its argument shapes and raises ValueError naming the argument;
// numerical failure throws LinAlgError, which module.cpp turns into numpy.linalg.LinAlgError, the
// error the Python references (the same equations in numpy) raise, so a caller handles both alike.

#pragma once

#include <pybind11/pybind11.h>
#include <pybind11/numpy.h>

#include <Eigen/Dense>

#include <limits>
#include <stdexcept>
#include <string>

namespace native {

namespace py = pybind11;

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Vector = Eigen::VectorXd;
using ConstMatrixMap = Eigen::Map<const RowMatrix>;
using MatrixMap = Eigen::Map<RowMatrix>;
using ConstVectorMap = Eigen::Map<const Vector>;
using VectorMap = Eigen::Map<Vector>;
// forcecast: lists and other dtypes are converted (copied); C-contiguous float64 is used in place.
using InArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct LinAlgError : std::runtime_error {
    using std::runtime_error::runtime_error;
};

inline ConstMatrixMap matrix_arg(const InArray& array, const char* name) {
    if (array.ndim() != 2) {
        throw py::value_error(std::string(name) + " must be a 2-D matrix, got " +
                              std::to_string(array.ndim()) + " dimensions");
    }
    return ConstMatrixMap(array.data(), array.shape(0), array.shape(1));
}

inline ConstVectorMap vector_arg(const InArray& array, const char* name, py::ssize_t size) {
    if (array.ndim() != 1 || (size >= 0 && array.shape(0) != size)) {
        throw py::value_error(std::string(name) + " must be a vector of " + std::to_string(size) +
                              " entries, got shape with " + std::to_string(array.ndim()) +
                              " dimensions and " + std::to_string(array.ndim() ? array.shape(0) : 0) +
                              " entries");
    }
    return ConstVectorMap(array.data(), array.shape(0));
}

inline py::array_t<double> new_vector(py::ssize_t size) { return py::array_t<double>(size); }

inline py::array_t<double> new_matrix(py::ssize_t rows, py::ssize_t cols) {
    return py::array_t<double>({rows, cols});  // C order
}

inline VectorMap vector_view(py::array_t<double>& array) {
    return VectorMap(array.mutable_data(), array.shape(0));
}

inline MatrixMap matrix_view(py::array_t<double>& array) {
    return MatrixMap(array.mutable_data(), array.shape(0), array.shape(1));
}

}  // namespace native
