// eq. 4, the generalized Jacobian J*, and the zero-momentum velocity of eq. 3 (solvers/model.py).

#include "floating_base.hpp"


namespace {

using namespace native;

// eq. 4

// (J* (6, n), X = H_b^{-1} H_bm (6, n)) from the floating-base mass matrix M (6+n, 6+n) and the
// end-effector frame Jacobian [J_b | J_m] (6, 6+n). H_b is SPD: Cholesky. J_bm = -X.
py::tuple generalized_jacobian(const InArray& mass_in, const InArray& jacobian_in) {
    const auto mass = matrix_arg(mass_in, "mass");
    const auto jac = matrix_arg(jacobian_in, "frame_jacobian");
    const auto nv = mass.rows();
    if (mass.cols() != nv || nv < 6) throw py::value_error("mass must be square with at least 6 rows");
    if (jac.cols() != nv) throw py::value_error("frame_jacobian must have as many columns as mass");
    auto generalized = new_matrix(jac.rows(), nv - 6);
    auto coupling = new_matrix(6, nv - 6);
    generalized_jacobian_into(mass, jac, matrix_view(generalized), matrix_view(coupling));
    return py::make_tuple(generalized, coupling);
}

// [J_bm theta_dot; theta_dot] (6 + n): the base twist that keeps the total momentum zero, then the
// joint rates (solvers.model.momentum_velocity).
py::array_t<double> momentum_velocity(const InArray& base_jacobian_in, const InArray& dq_in) {
    const auto base_jacobian = matrix_arg(base_jacobian_in, "base_jacobian");
    if (base_jacobian.rows() != 6) throw py::value_error("base_jacobian must have 6 rows");
    const auto dq = vector_arg(dq_in, "dq", base_jacobian.cols());
    auto out = new_vector(6 + dq.size());
    auto velocity = vector_view(out);
    velocity.head<6>().noalias() = base_jacobian * dq;
    velocity.tail(dq.size()) = dq;
    return out;
}

}  // namespace

void register_model(pybind11::module_& m) {
    m.def("generalized_jacobian", &generalized_jacobian, py::arg("mass"), py::arg("frame_jacobian"));
    m.def("momentum_velocity", &momentum_velocity, py::arg("base_jacobian"), py::arg("dq"));
}
