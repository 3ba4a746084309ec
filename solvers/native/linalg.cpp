// The pseudo-inverse and the minimum-norm solution J^+ x_dot (solvers/linalg.py).

#include "kernels.hpp"

#include <algorithm>
#include <cmath>

namespace native {

namespace {

// Pseudo-inverse

// mu^2 of the Nakamura-Hanafusa schedule: the compiled twin of solvers.linalg.damping_for.
double damping_for(double sigma_min, double threshold, double max_damping) {
    if (sigma_min >= threshold) return 0.0;
    const double ratio = sigma_min / threshold;
    return (1.0 - ratio * ratio) * max_damping * max_damping;
}

// The SVD route for a J of compile-time shape (Rows, Cols), or Eigen::Dynamic: with fixed sizes
// Eigen keeps the Jacobi sweeps' work arrays on the stack instead of allocating them per call.
template <int Rows, int Cols>
py::tuple svd_sized(const ConstMatrixMap& jac, const py::object& twist_in, double threshold,
                             double max_damping) {
    using Matrix = Eigen::Matrix<double, Rows, Cols, (Cols == 1 ? Eigen::ColMajor : Eigen::RowMajor)>;
    const auto rows = jac.rows(), cols = jac.cols();
    const auto rank = std::min(rows, cols);
    const Matrix jacobian = jac;
    // Eigen offers thin U for a dynamic column count only; the fixed shapes dispatched here are
    // wide, where the full U (m x m) is the thin one.
    constexpr int left_flag = Cols == Eigen::Dynamic ? Eigen::ComputeThinU : Eigen::ComputeFullU;
    static_assert(Cols == Eigen::Dynamic || Rows <= Cols, "fixed shapes must be wide");
    const Eigen::JacobiSVD<Matrix> svd(jacobian, left_flag | Eigen::ComputeFullV);
    const auto& sigma = svd.singularValues();
    const double sigma_min = sigma(rank - 1);
    if (!(sigma_min >= 0.0 && std::isfinite(sigma(0)))) throw LinAlgError("SVD of the Jacobian is not finite");
    const double mu2 = damping_for(sigma_min, threshold, max_damping);

    auto right_t_out = new_matrix(cols, cols);
    matrix_view(right_t_out) = svd.matrixV().transpose();
    auto sigma_out = new_vector(rank);
    vector_view(sigma_out) = sigma;
    auto inverse_out = new_vector(rank);
    auto inverse = vector_view(inverse_out);
    for (Eigen::Index i = 0; i < rank; ++i) {
        const double s = sigma(i);
        // exactly rank-deficient with damping disabled: truncate, never divide by zero
        inverse(i) = mu2 > 0.0 ? s / (s * s + mu2) : (s > 0.0 ? 1.0 / s : 0.0);
    }
    auto left_t_out = new_matrix(rank, rows);
    matrix_view(left_t_out) = svd.matrixU().leftCols(rank).transpose();

    py::object particular = py::none();
    if (!twist_in.is_none()) {
        const InArray twist_array = InArray::ensure(twist_in);
        if (!twist_array) throw py::value_error("twist must be a vector of floats");
        const auto twist = vector_arg(twist_array, "twist", rows);
        auto particular_out = new_vector(cols);
        const Vector weighted = inverse.cwiseProduct(svd.matrixU().leftCols(rank).transpose() * twist);
        vector_view(particular_out).noalias() = svd.matrixV().leftCols(rank) * weighted;
        particular = particular_out;
    }
    return py::make_tuple(right_t_out, sigma_out, sigma_min, std::sqrt(mu2), inverse_out, left_t_out, particular);
}

py::tuple svd_dispatch(const ConstMatrixMap& jac, const py::object& twist_in, double threshold, double max_damping) {
    const auto rows = jac.rows(), cols = jac.cols();
    if (rows == 6 && cols == 7) return svd_sized<6, 7>(jac, twist_in, threshold, max_damping);
    if (rows == 3 && cols == 7) return svd_sized<3, 7>(jac, twist_in, threshold, max_damping);
    return svd_sized<Eigen::Dynamic, Eigen::Dynamic>(jac, twist_in, threshold, max_damping);
}

void check_jacobian(const ConstMatrixMap& jac) {
    if (std::min(jac.rows(), jac.cols()) == 0) {
        throw LinAlgError("empty Jacobian of shape (" + std::to_string(jac.rows()) + ", " +
                          std::to_string(jac.cols()) + ")");
    }
    if (!jac.allFinite()) throw LinAlgError("SVD of the Jacobian is not finite");
}

// The SVD pseudo-inverse of J (m, n): (V^T (n, n), sigma (r,), sigma_min, mu,
// sigma_i / (sigma_i^2 + mu^2) (r,), U_r^T (r, m), J^+ x_dot (n,) or None), r = min(m, n).
// The rows of V^T past r span ker J.
py::tuple pseudoinverse(const InArray& jacobian_in, const py::object& twist_in, double threshold,
                        double max_damping) {
    const auto jac = matrix_arg(jacobian_in, "jacobian");
    check_jacobian(jac);
    return svd_dispatch(jac, twist_in, threshold, max_damping);
}

// The well-conditioned wide case without an SVD: J^T = Q R (Householder), so that
//   J^+ x_dot = Q_1 R^-T x_dot            (the minimum-norm solution, backward stable),
//   ker J = span Q_2                      (the last n - m columns of Q: exactly orthonormal),
//   sigma_i(J)^2 = eigenvalues of R^T R = J J^T.
// The Gram eigenvalues carry a relative error of about eps kappa^2, kappa = sigma_max / sigma_min,
// so this route is taken only for kappa <= kMaxQrCondition (error <= ~1e-8) and sigma_min >= the
// damping threshold (then no damping is needed); any other case is answered by the SVD. Returns
// None when it is not taken (or a value is not finite), else (kernel basis as rows (n - m, n),
// sigma (m,) descending, sigma_min, J^+ x_dot (n,)).
constexpr double kMaxQrCondition = 1e4;

template <int Rows, int Cols>
bool minimum_norm_qr_sized(const ConstMatrixMap& jac, const ConstVectorMap& twist, double threshold, MinimumNorm& out) {
    using Transposed = Eigen::Matrix<double, Cols, Rows>;
    using Square = Eigen::Matrix<double, Rows, Rows>;
    const auto rows = jac.rows(), cols = jac.cols();
    const Transposed jac_t = jac.transpose();
    const Eigen::HouseholderQR<Transposed> qr(jac_t);
    const Square r = qr.matrixQR().topRows(rows).template triangularView<Eigen::Upper>();
    const Square gram = r.transpose() * r;
    const Eigen::SelfAdjointEigenSolver<Square> eigen(gram, Eigen::EigenvaluesOnly);
    if (eigen.info() != Eigen::Success) return false;
    const auto& squares = eigen.eigenvalues();  // ascending
    const double sigma_min = std::sqrt(std::max(squares(0), 0.0));
    // kMaxQrCondition keeps the Gram eigenvalues' relative error, eps kappa^2, below ~1e-8
    const double sigma_max = std::sqrt(std::max(squares(rows - 1), 0.0));
    if (!(sigma_min >= threshold && sigma_min > 0.0 && sigma_min * kMaxQrCondition >= sigma_max &&
          std::isfinite(sigma_max))) {
        return false;
    }
    out.sigma.resize(rows);
    for (Eigen::Index i = 0; i < rows; ++i) out.sigma(i) = std::sqrt(squares(rows - 1 - i));
    out.sigma_min = sigma_min;
    // columns: [R^-T x_dot; 0] then e_m ... e_{n-1}; Q times them gives J^+ x_dot and ker J.
    Eigen::Matrix<double, Cols, Eigen::Dynamic> block = Eigen::Matrix<double, Cols, Eigen::Dynamic>::Zero(cols, cols - rows + 1);
    block.col(0).head(rows) = r.transpose().template triangularView<Eigen::Lower>().solve(twist);
    for (Eigen::Index j = rows; j < cols; ++j) block(j, j - rows + 1) = 1.0;
    block.applyOnTheLeft(qr.householderQ());
    out.kernel = block.rightCols(cols - rows).transpose();
    out.particular = block.col(0);
    return true;
}

}  // namespace

bool minimum_norm_qr_core(const ConstMatrixMap& jac, const ConstVectorMap& twist, double threshold, MinimumNorm& out) {
    const auto rows = jac.rows(), cols = jac.cols();
    if (!(rows < cols)) return false;
    if (rows == 6 && cols == 7) return minimum_norm_qr_sized<6, 7>(jac, twist, threshold, out);
    if (rows == 3 && cols == 7) return minimum_norm_qr_sized<3, 7>(jac, twist, threshold, out);
    return minimum_norm_qr_sized<Eigen::Dynamic, Eigen::Dynamic>(jac, twist, threshold, out);
}

namespace {

// J^+ x_dot and what the resolvers need of J, by the cheapest exact route: minimum_norm_qr's
// 4-tuple when it takes the case (wide J, sigma_min >= singular_threshold, kappa <= 1e4), else
// pseudoinverse's 7-tuple.
py::tuple minimum_norm(const InArray& jacobian_in, const InArray& twist_in, double threshold, double max_damping) {
    const auto jac = matrix_arg(jacobian_in, "jacobian");
    check_jacobian(jac);
    const auto twist = vector_arg(twist_in, "twist", jac.rows());
    const auto rows = jac.rows(), cols = jac.cols();
    MinimumNorm fast;
    if (minimum_norm_qr_core(jac, twist, threshold, fast)) {
        auto kernel_out = new_matrix(fast.kernel.rows(), cols);
        matrix_view(kernel_out) = fast.kernel;
        auto sigma_out = new_vector(rows);
        vector_view(sigma_out) = fast.sigma;
        auto particular_out = new_vector(cols);
        vector_view(particular_out) = fast.particular;
        return py::make_tuple(kernel_out, sigma_out, fast.sigma_min, particular_out);
    }
    return svd_dispatch(jac, twist_in, threshold, max_damping);
}

}  // namespace

}  // namespace native

using namespace native;

void register_linalg(pybind11::module_& m) {
    m.def("minimum_norm", &minimum_norm, py::arg("jacobian"), py::arg("twist"), py::arg("singular_threshold"),
          py::arg("max_damping"));
    m.def("damping_for", &damping_for, py::arg("sigma_min"), py::arg("singular_threshold"), py::arg("max_damping"),
          "Compiled twin of solvers.linalg.damping_for (mu^2 of the damping schedule).");
    m.def("pseudoinverse", &pseudoinverse, py::arg("jacobian"), py::arg("twist"), py::arg("singular_threshold"),
          py::arg("max_damping"));
}
