// eq. 4, the generalized Jacobian, in one place: solvers._native (model.cpp, from the arrays
// Python's Pinocchio computed) and solvers._kinematics (from its own crba and frame Jacobian) both
// call this, so the two paths do the same arithmetic in the same order.

#pragma once

#include "arrays.hpp"

namespace native {

// X = H_b^{-1} H_bm (6, n) from the floating-base mass matrix M (6+n, 6+n); J_bm = -X (eq. 3).
// H_b is SPD: Cholesky (LinAlgError when it is not). The caller checks the shapes.
inline void base_coupling_into(const ConstMatrixMap& mass, MatrixMap coupling) {
    const auto n = mass.rows() - 6;
    const Eigen::Matrix<double, 6, 6> base_inertia = mass.topLeftCorner<6, 6>();
    const Eigen::LLT<Eigen::Matrix<double, 6, 6>> cholesky(base_inertia);
    if (cholesky.info() != Eigen::Success) throw LinAlgError("base inertia H_b is not positive definite");
    coupling.noalias() = cholesky.solve(mass.topRightCorner(6, n));
    if (!coupling.allFinite()) throw LinAlgError("base inertia H_b is not positive definite");
}

// J* = J_m - J_b X (eq. 4) and X from M and the end-effector frame Jacobian [J_b | J_m] (rows, 6+n);
// `generalized` is (rows, n), `coupling` (6, n).
inline void generalized_jacobian_into(const ConstMatrixMap& mass, const ConstMatrixMap& jac, MatrixMap generalized,
                                      MatrixMap coupling) {
    base_coupling_into(mass, coupling);
    generalized.noalias() = jac.rightCols(mass.rows() - 6);
    generalized.noalias() -= jac.leftCols(6) * coupling;
}

}  // namespace native
