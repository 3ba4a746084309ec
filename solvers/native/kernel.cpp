// solvers._native: the per-step arithmetic of a resolve, compiled.
//
// Why this exists: the matrices are tiny (J* is 6 x 7), so a resolve step in numpy/LAPACK is
// dominated by per-call interpreter overhead (about 0.5-1.5 us per numpy or f2py call, a dozen
// calls per step), not by arithmetic. Each function here replaces one group of such calls with
// one call; the maths is the same as the Python docstrings that call it, which cite the paper's
// equations:
//
//   generalized_jacobian   eq. 4:  J* = J_m - J_b H_b^{-1} H_bm            (solvers/model.py)
//   minimum_norm, pseudoinverse
//                          J^+ x_dot, ker J, singular values (QR or SVD)   (solvers/linalg.py)
//   gpm_line               eqs. 8-11 for a one-dimensional kernel          (solvers/resolvers/gpm.py)
//   solve_line, line_answer, qp_lane
//                          the slack QP in closed form on a 1-D kernel     (solvers/resolvers/qp/line.py)
//   diagnose               the common diagnostics of resolve()             (solvers/resolvers/base.py)
//
// Linear algebra is Eigen's (LLT, HouseholderQR, SelfAdjointEigenSolver, JacobiSVD); nothing numerical is hand-rolled beyond the
// closed forms of the paper's one-dimensional problems. Every function checks its argument
// shapes and raises ValueError naming the argument; numerical failure raises
// numpy.linalg.LinAlgError, as the numpy code it replaced did.

#include <pybind11/pybind11.h>
#include <pybind11/numpy.h>

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace py = pybind11;

namespace {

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

ConstMatrixMap matrix_arg(const InArray& array, const char* name) {
    if (array.ndim() != 2) {
        throw py::value_error(std::string(name) + " must be a 2-D matrix, got " +
                              std::to_string(array.ndim()) + " dimensions");
    }
    return ConstMatrixMap(array.data(), array.shape(0), array.shape(1));
}

ConstVectorMap vector_arg(const InArray& array, const char* name, py::ssize_t size) {
    if (array.ndim() != 1 || (size >= 0 && array.shape(0) != size)) {
        throw py::value_error(std::string(name) + " must be a vector of " + std::to_string(size) +
                              " entries, got shape with " + std::to_string(array.ndim()) +
                              " dimensions and " + std::to_string(array.ndim() ? array.shape(0) : 0) +
                              " entries");
    }
    return ConstVectorMap(array.data(), array.shape(0));
}

py::array_t<double> new_vector(py::ssize_t size) { return py::array_t<double>(size); }

py::array_t<double> new_matrix(py::ssize_t rows, py::ssize_t cols) {
    return py::array_t<double>({rows, cols});  // C order
}

VectorMap vector_view(py::array_t<double>& array) {
    return VectorMap(array.mutable_data(), array.shape(0));
}

MatrixMap matrix_view(py::array_t<double>& array) {
    return MatrixMap(array.mutable_data(), array.shape(0), array.shape(1));
}

// ------------------------------------------------------------------------------------------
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

// ------------------------------------------------------------------------------------------
// Pseudo-inverse

// mu^2 of the Nakamura-Hanafusa schedule (solvers.linalg.damping_for).
double damping_squared(double sigma_min, double threshold, double max_damping) {
    if (sigma_min >= threshold) return 0.0;
    const double ratio = sigma_min / threshold;
    return (1.0 - ratio * ratio) * max_damping * max_damping;
}

// The SVD route for a J of compile-time shape (Rows, Cols), or Eigen::Dynamic: fixed sizes keep
// Eigen's Jacobi sweeps off the heap (6.4 -> 5.4 us per call for 6 x 7, measured here).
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
    const double mu2 = damping_squared(sigma_min, threshold, max_damping);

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
py::object minimum_norm_qr(const ConstMatrixMap& jac, const ConstVectorMap& twist, double threshold) {
    using Transposed = Eigen::Matrix<double, Cols, Rows>;
    using Square = Eigen::Matrix<double, Rows, Rows>;
    const auto rows = jac.rows(), cols = jac.cols();
    const Transposed jac_t = jac.transpose();
    const Eigen::HouseholderQR<Transposed> qr(jac_t);
    const Square r = qr.matrixQR().topRows(rows).template triangularView<Eigen::Upper>();
    const Square gram = r.transpose() * r;
    const Eigen::SelfAdjointEigenSolver<Square> eigen(gram, Eigen::EigenvaluesOnly);
    if (eigen.info() != Eigen::Success) return py::none();
    const auto& squares = eigen.eigenvalues();  // ascending
    const double sigma_min = std::sqrt(std::max(squares(0), 0.0));
    // kMaxQrCondition keeps the Gram eigenvalues' relative error, eps kappa^2, below ~1e-8
    const double sigma_max = std::sqrt(std::max(squares(rows - 1), 0.0));
    if (!(sigma_min >= threshold && sigma_min > 0.0 && sigma_min * kMaxQrCondition >= sigma_max &&
          std::isfinite(sigma_max))) {
        return py::none();
    }
    auto sigma_out = new_vector(rows);
    auto sigma = vector_view(sigma_out);
    for (Eigen::Index i = 0; i < rows; ++i) sigma(i) = std::sqrt(squares(rows - 1 - i));
    // columns: [R^-T x_dot; 0] then e_m ... e_{n-1}; Q times them gives J^+ x_dot and ker J.
    Eigen::Matrix<double, Cols, Eigen::Dynamic> block = Eigen::Matrix<double, Cols, Eigen::Dynamic>::Zero(cols, cols - rows + 1);
    block.col(0).head(rows) = r.transpose().template triangularView<Eigen::Lower>().solve(twist);
    for (Eigen::Index j = rows; j < cols; ++j) block(j, j - rows + 1) = 1.0;
    block.applyOnTheLeft(qr.householderQ());
    auto kernel_out = new_matrix(cols - rows, cols);
    matrix_view(kernel_out) = block.rightCols(cols - rows).transpose();
    auto particular_out = new_vector(cols);
    vector_view(particular_out) = block.col(0);
    return py::make_tuple(kernel_out, sigma_out, sigma_min, particular_out);
}

// J^+ x_dot and what the resolvers need of J, by the cheapest exact route: minimum_norm_qr's
// 4-tuple when it takes the case (wide J, sigma_min >= singular_threshold, kappa <= 1e4), else
// pseudoinverse's 7-tuple.
py::tuple minimum_norm(const InArray& jacobian_in, const InArray& twist_in, double threshold, double max_damping) {
    const auto jac = matrix_arg(jacobian_in, "jacobian");
    check_jacobian(jac);
    const auto twist = vector_arg(twist_in, "twist", jac.rows());
    const auto rows = jac.rows(), cols = jac.cols();
    if (rows < cols) {
        py::object fast;
        if (rows == 6 && cols == 7) {
            fast = minimum_norm_qr<6, 7>(jac, twist, threshold);
        } else if (rows == 3 && cols == 7) {
            fast = minimum_norm_qr<3, 7>(jac, twist, threshold);
        } else {
            fast = minimum_norm_qr<Eigen::Dynamic, Eigen::Dynamic>(jac, twist, threshold);
        }
        if (!fast.is_none()) return fast;
    }
    return svd_dispatch(jac, twist_in, threshold, max_damping);
}

// ------------------------------------------------------------------------------------------
// GPM, eqs. 8-11, one-dimensional kernel spanned by the unit vector n

enum Factor { kBalanced = 0, kSun = 1, kConstant = 2 };

// (theta_dot, k used, lambda used, gamma, H, |P grad H|): see solvers/resolvers/gpm.py.
py::tuple gpm_line(const InArray& dq_now_in, const InArray& particular_in, const InArray& normal_in,
                   double stribeck_velocity, double pole_guard, double lambda, double rho, int factor) {
    const auto dq_now = vector_arg(dq_now_in, "dq_now", -1);
    const auto n = dq_now.size();
    const auto particular = vector_arg(particular_in, "particular", n);
    const auto normal = vector_arg(normal_in, "null_vector", n);
    const double vs2 = stribeck_velocity * stribeck_velocity;
    const double guard = pole_guard * vs2;
    double h_value = 0.0, along_null = 0.0, along_step = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
        const double rate = dq_now(i);
        double gap = rate * rate - vs2;  // the pole of eq. 9 at |theta_dot_i| = v_s, guarded
        if (-guard < gap && gap < guard) gap = gap >= 0.0 ? guard : -guard;
        // only when pole_guard * v_s^2 underflows to 0 (v_s < ~1e-154): no finite H exists
        if (gap == 0.0) throw py::value_error("performance index H (eq. 9) has a pole at theta_dot_now: the pole guard underflows for this stribeck_velocity");
        const double inverse = 1.0 / gap;
        const double inverse_sq = inverse * inverse;
        h_value += inverse_sq;
        const double derivative = -4.0 * rate * inverse_sq * inverse;  // dH/dtheta_dot_i
        along_null += derivative * normal(i);
        along_step += derivative * (particular(i) - rate);
    }
    const double projected_norm = std::fabs(along_null);
    const double particular_norm = particular.stableNorm();
    double k = lambda;
    if (factor != kConstant) {
        const double denominator = factor == kSun ? particular_norm + projected_norm
                                                  : std::hypot(particular_norm, projected_norm) + rho;
        k = denominator > 0.0 ? lambda * particular_norm / denominator : 0.0;
    }
    // gamma < 0 only can lower H; NaN compares false and closes the gate too
    const double gamma = along_step + k * projected_norm * projected_norm;
    auto dq_out = new_vector(n);
    auto dq = vector_view(dq_out);
    double lambda_used = 0.0, k_used = 0.0;
    if (gamma < 0.0) {
        lambda_used = lambda;
        k_used = k;
        dq = particular + (k * along_null) * normal;
    } else {
        dq = particular;
    }
    return py::make_tuple(dq_out, k_used, lambda_used, gamma, h_value, projected_norm);
}

// ------------------------------------------------------------------------------------------
// The slack QP on a one-dimensional kernel (solvers/resolvers/qp/line.py has the maths)

struct LineParameters {
    double stribeck_velocity;
    double margin;
    double dq_max;  // +inf: no speed limit
    double slack_linear_weight;
    double slack_quadratic_weight;
    double continuity_weight;
    double zero_fraction;  // signs.ZERO_FRACTION
    double still_joint;    // line.STILL_JOINT
};

enum Stage { kNone = -1, kHard = 0, kSlack = 1 };

struct LineSolution {
    int stage;
    double z;  // NaN: the stage returned is infeasible
    std::vector<double> signs;
};

struct Event {
    double breakpoint;
    double d_square;
    double d_linear;
    // lexicographic, as Python sorts (breakpoint, d_square, d_linear) tuples: ties at one
    // breakpoint are applied in a fixed order
    bool operator<(const Event& other) const {
        if (breakpoint != other.breakpoint) return breakpoint < other.breakpoint;
        if (d_square != other.d_square) return d_square < other.d_square;
        return d_linear < other.d_linear;
    }
};

// The minimiser z along n of one stage (stage kNone: the first feasible of hard and slack).
// signs empty: chosen by the keep policy in the same pass.
LineSolution solve_line_core(const ConstVectorMap& normal, const ConstVectorMap& particular,
                             const ConstVectorMap& current, const double* given_signs,
                             const LineParameters& p, int stage) {
    const double vs = p.stribeck_velocity;
    const double floor = (1.0 + p.margin) * vs;
    const double limit = p.dq_max;
    const bool bounded = limit < kInf;
    const double linear_weight = p.slack_linear_weight * vs;  // w_1 per rad/s of slack
    const double quadratic_weight = p.slack_quadratic_weight;
    const double zero = p.zero_fraction * vs;
    const auto n = normal.size();
    LineSolution out{stage, kNaN, std::vector<double>(static_cast<size_t>(n))};
    double c = 0.0;
    double lo = -kInf, hi = kInf;          // the floors' interval (hard stage)
    double box_lo = -kInf, box_hi = kInf;  // the speed limit's interval (both stages)
    bool floors_possible = true, box_possible = true;
    double curvature = 0.0, offset = 0.0;  // slacks active at z -> -inf: sum alpha^2, alpha (w_1 + w_2 r)
    std::vector<Event> events;
    events.reserve(static_cast<size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) {
        const double n_i = normal(i), p_i = particular(i), now = current(i);
        bool positive;
        if (given_signs == nullptr) {  // keep: sign of theta_dot_now when clear of the band, else of p
            positive = now >= vs || (now > -vs && p_i >= -zero);
        } else {
            positive = given_signs[i] > 0.0;
        }
        double alpha, r;
        if (positive) {
            out.signs[static_cast<size_t>(i)] = 1.0;
            alpha = n_i;
            r = floor - p_i;
        } else {
            out.signs[static_cast<size_t>(i)] = -1.0;
            alpha = -n_i;
            r = floor + p_i;
        }
        c += n_i * (now - p_i);
        if (alpha > p.still_joint) {  // floor: z >= r / alpha; slack active left of it
            const double breakpoint = r / alpha;
            if (breakpoint > lo) lo = breakpoint;
            const double square = alpha * alpha, linear = alpha * (linear_weight + quadratic_weight * r);
            curvature += square;
            offset += linear;
            events.push_back({breakpoint, -square, -linear});
        } else if (alpha < -p.still_joint) {  // floor: z <= r / alpha; slack active right of it
            const double breakpoint = r / alpha;
            if (breakpoint < hi) hi = breakpoint;
            events.push_back({breakpoint, alpha * alpha, alpha * (linear_weight + quadratic_weight * r)});
        } else if (r > 0.0) {  // a joint the null space cannot move, below its floor
            floors_possible = false;
        }
        if (bounded) {
            double low, high;
            if (n_i > p.still_joint) {
                low = (-limit - p_i) / n_i;
                high = (limit - p_i) / n_i;
            } else if (n_i < -p.still_joint) {
                low = (limit - p_i) / n_i;
                high = (-limit - p_i) / n_i;
            } else {
                if (!(-limit <= p_i && p_i <= limit)) box_possible = false;
                continue;
            }
            if (low > box_lo) box_lo = low;
            if (high < box_hi) box_hi = high;
        }
    }
    c *= p.continuity_weight;
    const double a = 1.0 + p.continuity_weight;
    box_possible = box_possible && box_lo <= box_hi;
    if (stage != kSlack) {
        if (lo < box_lo) lo = box_lo;
        if (hi > box_hi) hi = box_hi;
        if (floors_possible && box_possible && lo <= hi) {
            const double z = c / a;
            out.stage = kHard;
            out.z = z < lo ? lo : (z > hi ? hi : z);
            return out;
        }
        if (stage == kHard) {
            out.stage = kHard;
            return out;
        }
    }
    out.stage = kSlack;
    if (!box_possible) return out;
    std::sort(events.begin(), events.end());
    double left = -kInf;
    double z = (c + offset) / (a + quadratic_weight * curvature);
    for (const Event& event : events) {
        z = (c + offset) / (a + quadratic_weight * curvature);
        if (z <= event.breakpoint) break;
        curvature += event.d_square;
        offset += event.d_linear;
        left = event.breakpoint;
        z = (c + offset) / (a + quadratic_weight * curvature);
    }
    if (z < left) z = left;
    out.z = z < box_lo ? box_lo : (z > box_hi ? box_hi : z);
    return out;
}

struct LineAnswer {
    bool ok;
    py::array_t<double> dq;
    std::vector<double> slack;
    double objective;
};

// theta_dot = p + z n, checked (the tolerances of qp/verify.py), with its slack and objective.
LineAnswer line_answer_core(const ConstMatrixMap& jac, const ConstVectorMap& twist, const ConstVectorMap& normal,
                            const ConstVectorMap& particular, const ConstVectorMap& current,
                            const std::vector<double>& signs, int stage, double z, const LineParameters& p,
                            double floor_tolerance, double residual_tolerance) {
    const double vs = p.stribeck_velocity;
    const double tolerance = floor_tolerance * vs;
    const double floor = (1.0 + p.margin) * vs;
    const double lowest = floor - tolerance;
    const double limit = p.dq_max + tolerance;
    const auto n = normal.size();
    LineAnswer out{false, new_vector(n), std::vector<double>(static_cast<size_t>(n), 0.0), 0.0};
    auto dq = vector_view(out.dq);
    double continuity = 0.0, total = 0.0, squares = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
        const double d = particular(i) + normal(i) * z;
        const double sign = signs[static_cast<size_t>(i)];
        double e = 0.0;
        if (stage != kHard) {
            e = floor - sign * d;  // the slack that makes the floor hold
            if (!(e <= tolerance)) {  // active slack (NaN goes here and fails below)
                total += e;
                squares += e * e;
            } else {  // floor held, or short by rounding only
                e = 0.0;
            }
        }
        if (!(sign * d + e >= lowest && -limit <= d && d <= limit)) return out;  // NaN fails too
        dq(i) = d;
        out.slack[static_cast<size_t>(i)] = e;
        const double step = d - current(i);
        continuity += step * step;
    }
    // |theta_dot - p|^2 = z^2: n is a unit singular vector
    out.objective = (0.5 * z * z + 0.5 * p.continuity_weight * continuity + p.slack_linear_weight * vs * total +
                     0.5 * p.slack_quadratic_weight * squares) / (vs * vs);
    const double residual = (jac * dq - twist).stableNorm();
    out.ok = residual <= residual_tolerance;  // NaN fails
    return out;
}

LineParameters line_parameters(const py::tuple& values) {
    if (values.size() != 8) throw py::value_error("line parameters must be an 8-tuple");
    return LineParameters{values[0].cast<double>(), values[1].cast<double>(), values[2].cast<double>(),
                          values[3].cast<double>(), values[4].cast<double>(), values[5].cast<double>(),
                          values[6].cast<double>(), values[7].cast<double>()};
}

// sigma from None (nullptr: the keep policy) or a vector of n floats, held alive by ``holder``.
const double* optional_signs(const py::object& signs_in, InArray& holder, py::ssize_t n) {
    if (signs_in.is_none()) return nullptr;
    holder = InArray::ensure(signs_in);
    if (!holder) throw py::value_error("signs must be a vector of floats");
    return vector_arg(holder, "signs", n).data();
}

py::list to_list(const std::vector<double>& values) {
    py::list out(values.size());
    for (size_t i = 0; i < values.size(); ++i) out[i] = values[i];
    return out;
}

// (stage, z or None, signs list) for the given stage (-1: first feasible of hard and slack).
py::tuple solve_line(const InArray& normal_in, const InArray& particular_in, const InArray& current_in,
                     const py::object& signs_in, const py::tuple& parameters, int stage) {
    const auto normal = vector_arg(normal_in, "normal", -1);
    const auto n = normal.size();
    const auto particular = vector_arg(particular_in, "particular", n);
    const auto current = vector_arg(current_in, "current", n);
    InArray signs_array;
    const double* signs = optional_signs(signs_in, signs_array, n);
    const LineSolution solution = solve_line_core(normal, particular, current, signs, line_parameters(parameters), stage);
    py::object z = std::isnan(solution.z) ? py::object(py::none()) : py::object(py::float_(solution.z));
    return py::make_tuple(solution.stage, z, to_list(solution.signs));
}

struct LaneVectors {
    ConstMatrixMap jac;
    ConstVectorMap twist, normal, particular, current;
};

// J (m, n), x_dot (m), n, p and theta_dot_now (n each), shapes checked.
LaneVectors lane_vectors(const InArray& jacobian_in, const InArray& twist_in, const InArray& normal_in,
                         const InArray& particular_in, const InArray& current_in) {
    const auto jac = matrix_arg(jacobian_in, "jacobian");
    const auto n = jac.cols();
    return LaneVectors{jac, vector_arg(twist_in, "twist", jac.rows()), vector_arg(normal_in, "normal", n),
                       vector_arg(particular_in, "particular", n), vector_arg(current_in, "current", n)};
}

// (dq, slack list, objective) or None when the answer fails a check.
py::object line_answer(const InArray& jacobian_in, const InArray& twist_in, const InArray& normal_in,
                       const InArray& particular_in, const InArray& current_in, const InArray& signs_in, int stage,
                       double z, const py::tuple& parameters, double floor_tolerance, double residual_tolerance) {
    const LaneVectors v = lane_vectors(jacobian_in, twist_in, normal_in, particular_in, current_in);
    const auto& [jac, twist, normal, particular, current] = v;
    const auto n = jac.cols();
    const auto signs_map = vector_arg(signs_in, "signs", n);
    const std::vector<double> signs(signs_map.data(), signs_map.data() + n);
    LineAnswer answer = line_answer_core(jac, twist, normal, particular, current, signs, stage, z,
                                         line_parameters(parameters), floor_tolerance, residual_tolerance);
    if (!answer.ok) return py::none();
    return py::make_tuple(answer.dq, to_list(answer.slack), answer.objective);
}

// The fast lane: solve_line (first feasible stage) then line_answer. None when the lane cannot
// answer (slack stage infeasible, or a failed check); else (stage, dq, slack list, signs list of
// +-1 ints, objective).
py::object qp_lane(const InArray& jacobian_in, const InArray& twist_in, const InArray& normal_in,
                   const InArray& particular_in, const InArray& current_in, const py::object& signs_in,
                   const py::tuple& parameters, double floor_tolerance, double residual_tolerance) {
    const LaneVectors v = lane_vectors(jacobian_in, twist_in, normal_in, particular_in, current_in);
    const auto& [jac, twist, normal, particular, current] = v;
    const auto n = jac.cols();
    InArray signs_array;
    const double* signs = optional_signs(signs_in, signs_array, n);
    const LineParameters p = line_parameters(parameters);
    const LineSolution solution = solve_line_core(normal, particular, current, signs, p, kNone);
    if (std::isnan(solution.z)) return py::none();
    LineAnswer answer = line_answer_core(jac, twist, normal, particular, current, solution.signs, solution.stage,
                                         solution.z, p, floor_tolerance, residual_tolerance);
    if (!answer.ok) return py::none();
    py::list sign_ints(static_cast<size_t>(n));
    for (size_t i = 0; i < static_cast<size_t>(n); ++i) sign_ints[i] = solution.signs[i] > 0.0 ? 1 : -1;
    return py::make_tuple(solution.stage, answer.dq, to_list(answer.slack), sign_ints, answer.objective);
}

// ------------------------------------------------------------------------------------------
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

PYBIND11_MODULE(_native, module) {
    module.doc() = "Compiled per-step arithmetic of stribeck's resolvers (see kernel.cpp).";
    static py::object linalg_error = py::module_::import("numpy.linalg").attr("LinAlgError");
    py::register_exception_translator([](std::exception_ptr pointer) {
        try {
            if (pointer) std::rethrow_exception(pointer);
        } catch (const LinAlgError& error) {
            PyErr_SetString(linalg_error.ptr(), error.what());
        }
    });
    module.def("generalized_jacobian", &generalized_jacobian, py::arg("mass"), py::arg("frame_jacobian"));
    module.def("minimum_norm", &minimum_norm, py::arg("jacobian"), py::arg("twist"), py::arg("singular_threshold"),
               py::arg("max_damping"));
    module.def("pseudoinverse", &pseudoinverse, py::arg("jacobian"), py::arg("twist"), py::arg("singular_threshold"),
               py::arg("max_damping"));
    module.def("gpm_line", &gpm_line, py::arg("dq_now"), py::arg("particular"), py::arg("null_vector"),
               py::arg("stribeck_velocity"), py::arg("pole_guard"), py::arg("lambda_"), py::arg("rho"),
               py::arg("factor"));
    module.def("solve_line", &solve_line, py::arg("normal"), py::arg("particular"), py::arg("current"),
               py::arg("signs"), py::arg("parameters"), py::arg("stage"));
    module.def("line_answer", &line_answer, py::arg("jacobian"), py::arg("twist"), py::arg("normal"),
               py::arg("particular"), py::arg("current"), py::arg("signs"), py::arg("stage"), py::arg("z"),
               py::arg("parameters"), py::arg("floor_tolerance"), py::arg("residual_tolerance"));
    module.def("qp_lane", &qp_lane, py::arg("jacobian"), py::arg("twist"), py::arg("normal"), py::arg("particular"),
               py::arg("current"), py::arg("signs"), py::arg("parameters"), py::arg("floor_tolerance"),
               py::arg("residual_tolerance"));
    module.def("diagnose", &diagnose, py::arg("jacobian"), py::arg("twist"), py::arg("dq"), py::arg("floor"));
}
