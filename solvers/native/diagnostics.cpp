// resolve()'s common diagnostics (solvers/resolvers/base.py).

#include "arrays.hpp"

#include <cmath>

namespace {

using namespace native;

// resolve()'s common diagnostics

// (finite, ||J dq - x_dot||, min_i |dq_i|, indices with |dq_i| < floor). ``finite``: every dq_i is
// finite. The residual is inf or NaN when it cannot be represented.
py::tuple diagnose(const InArray& jacobian_in, const InArray& twist_in, const InArray& dq_in, double floor) {
    const auto jac = matrix_arg(jacobian_in, "jacobian");
    const auto twist = vector_arg(twist_in, "twist", jac.rows());
    const auto dq = vector_arg(dq_in, "dq", jac.cols());
    const bool finite = dq.allFinite();
    const double residual = (jac * dq - twist).stableNorm();
    double smallest = dq.size() ? kInf : 0.0;
    py::list below;
    for (Eigen::Index i = 0; i < dq.size(); ++i) {
        const double magnitude = std::fabs(dq(i));
        if (magnitude < smallest) smallest = magnitude;
        if (magnitude < floor) below.append(static_cast<py::ssize_t>(i));
    }
    return py::make_tuple(finite, residual, smallest + 0.0, py::tuple(below));
}

}  // namespace

void register_diagnostics(pybind11::module_& m) {
    m.def("diagnose", &diagnose, py::arg("jacobian"), py::arg("twist"), py::arg("dq"), py::arg("floor"));
}
