// The gradient projection method, eqs. 8-11: the compiled twin of gpm_step in
// solvers/resolvers/gpm.py, which is the reference (the maths is in its docstring; the tests run
// both on the same inputs and compare).

#include "arrays.hpp"

#include <cmath>

namespace {

using namespace native;

// GpmParameters.factor; exposed to Python as _native.GpmFactor with the same member names.
enum class GpmFactor { balanced, sun, constant };

// (theta_dot, k used, lambda used, gamma, H, |P grad H|) for an orthonormal basis of ker J as the
// rows of null_rows (k, n), any k >= 0: P grad H = N^T (N grad H) and |P grad H| = |N grad H|.
py::tuple gpm_step(const InArray& dq_now_in, const InArray& particular_in, const InArray& null_rows_in,
                   double stribeck_velocity, double pole_guard, double lambda, double rho, GpmFactor factor) {
    const auto dq_now = vector_arg(dq_now_in, "dq_now", -1);
    const auto n = dq_now.size();
    const auto particular = vector_arg(particular_in, "particular", n);
    const auto null_rows = matrix_arg(null_rows_in, "null_rows");
    if (null_rows.cols() != n) throw py::value_error("null_rows must have one column per joint");
    const double vs2 = stribeck_velocity * stribeck_velocity;
    const double guard = pole_guard * vs2;
    Vector gradient(n);
    double h_value = 0.0, along_step = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
        const double rate = dq_now(i);
        double gap = rate * rate - vs2;  // the pole of eq. 9 at |theta_dot_i| = v_s, guarded
        if (-guard < gap && gap < guard) gap = gap >= 0.0 ? guard : -guard;
        // only when pole_guard * v_s^2 underflows to 0 (v_s < ~1e-154): no finite H exists
        if (gap == 0.0) throw py::value_error("performance index H (eq. 9) has a pole at theta_dot_now: the pole guard underflows for this stribeck_velocity");
        const double inverse = 1.0 / gap;
        const double inverse_sq = inverse * inverse;
        h_value += inverse_sq;
        gradient(i) = -4.0 * rate * inverse_sq * inverse;  // dH/dtheta_dot_i
        along_step += gradient(i) * (particular(i) - rate);
    }
    const Vector along_null = null_rows * gradient;  // N grad H
    const double projected_norm = along_null.stableNorm();
    const double particular_norm = particular.stableNorm();
    double k = lambda;
    if (factor != GpmFactor::constant) {
        const double denominator = factor == GpmFactor::sun ? particular_norm + projected_norm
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
        dq.noalias() = particular + k * (null_rows.transpose() * along_null);
    } else {
        dq = particular;
    }
    return py::make_tuple(dq_out, k_used, lambda_used, gamma, h_value, projected_norm);
}

}  // namespace

void register_gpm(pybind11::module_& m) {
    py::enum_<GpmFactor>(m, "GpmFactor", "GpmParameters.factor: eq. 11, Sun's eq. 1, or k = lambda.")
        .value("balanced", GpmFactor::balanced)
        .value("sun", GpmFactor::sun)
        .value("constant", GpmFactor::constant);
    m.def("gpm_step", &gpm_step, py::arg("dq_now"), py::arg("particular"), py::arg("null_rows"),
          py::arg("stribeck_velocity"), py::arg("pole_guard"), py::arg("lambda_"), py::arg("rho"), py::arg("factor"),
          "Compiled twin of solvers.resolvers.gpm.gpm_step (eqs. 8-11, any kernel dimension).");
}
