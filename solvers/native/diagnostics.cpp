// resolve()'s common diagnostics (solvers/resolvers/base.py).

#include "kernels.hpp"

#include <cmath>

namespace native {

// ``finite``: every dq_i is finite; the residual is inf or NaN when it cannot be represented.
Diagnosis diagnose_core(const ConstMatrixMap& jac, const ConstVectorMap& twist, const ConstVectorMap& dq, double floor) {
    Diagnosis out{dq.allFinite(), (jac * dq - twist).stableNorm(), dq.size() ? kInf : 0.0, {}};
    for (Eigen::Index i = 0; i < dq.size(); ++i) {
        const double magnitude = std::fabs(dq(i));
        if (magnitude < out.min_abs) out.min_abs = magnitude;
        if (magnitude < floor) out.below.push_back(static_cast<long>(i));
    }
    out.min_abs += 0.0;  // -0.0 -> 0.0
    return out;
}

}  // namespace native

namespace {

using namespace native;

// (finite, ||J dq - x_dot||, min_i |dq_i|, indices with |dq_i| < floor).
py::tuple diagnose(const InArray& jacobian_in, const InArray& twist_in, const InArray& dq_in, double floor) {
    const auto jac = matrix_arg(jacobian_in, "jacobian");
    const Diagnosis found = diagnose_core(jac, vector_arg(twist_in, "twist", jac.rows()),
                                          vector_arg(dq_in, "dq", jac.cols()), floor);
    return py::make_tuple(found.finite, found.residual, found.min_abs, indices_tuple(found.below));
}

}  // namespace

void register_diagnostics(pybind11::module_& m) {
    m.def("diagnose", &diagnose, py::arg("jacobian"), py::arg("twist"), py::arg("dq"), py::arg("floor"));
}
