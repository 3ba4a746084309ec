// eq. 4, the generalized Jacobian J* (solvers/model.py).

#include "arrays.hpp"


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
    const auto n = nv - 6;
    const Eigen::Matrix<double, 6, 6> base_inertia = mass.topLeftCorner<6, 6>();
    const Eigen::LLT<Eigen::Matrix<double, 6, 6>> cholesky(base_inertia);
    if (cholesky.info() != Eigen::Success) throw LinAlgError("base inertia H_b is not positive definite");
    auto coupling_out = new_matrix(6, n);
    auto coupling = matrix_view(coupling_out);
    coupling.noalias() = cholesky.solve(mass.topRightCorner(6, n));
    if (!coupling.allFinite()) throw LinAlgError("base inertia H_b is not positive definite");
    auto generalized_out = new_matrix(jac.rows(), n);
    auto generalized = matrix_view(generalized_out);
    generalized.noalias() = jac.rightCols(n);
    generalized.noalias() -= jac.leftCols(6) * coupling;
    return py::make_tuple(generalized_out, coupling_out);
}

}  // namespace

void register_model(pybind11::module_& m) {
    m.def("generalized_jacobian", &generalized_jacobian, py::arg("mass"), py::arg("frame_jacobian"));
}
