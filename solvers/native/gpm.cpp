// The gradient projection method, eqs. 8-11 (solvers/resolvers/gpm.py).

#include "arrays.hpp"

#include <cmath>

namespace {

using namespace native;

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

}  // namespace

void register_gpm(pybind11::module_& m) {
    m.def("gpm_line", &gpm_line, py::arg("dq_now"), py::arg("particular"), py::arg("null_vector"),
          py::arg("stribeck_velocity"), py::arg("pole_guard"), py::arg("lambda_"), py::arg("rho"), py::arg("factor"));
}
