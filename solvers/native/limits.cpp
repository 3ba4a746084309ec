// The joint limits' velocity box and the safety layer's checks (solvers/limits.py).
//
// Compiled twins of the plain-Python references of the same names in solvers/limits.py
// (tests/solvers/test_twins.py compares them): every resolve of the service and every simulated
// control step calls them, and on a 7-vector the Python loops cost more than the resolve itself.

#include "arrays.hpp"

#include <algorithm>
#include <cmath>

namespace {

using namespace native;

// (lower, upper, outside): the box max(rate (q_min - q), -v_max) <= theta_dot <= min(rate (q_max - q), v_max)
// per joint, and the joints whose q is outside [q_min, q_max] (or NaN). ``limits`` is (3, n): rows
// q_min, q_max, v_max (+-inf where a joint has none). Raises ValueError for a non-finite q.
py::tuple velocity_box(const InArray& q_in, const InArray& limits_in, double rate) {
    const auto limits = matrix_arg(limits_in, "limits");
    if (limits.rows() != 3) throw py::value_error("limits must have 3 rows (q_min, q_max, v_max)");
    const auto q = vector_arg(q_in, "q", limits.cols());
    auto lower = new_vector(q.size());
    auto upper = new_vector(q.size());
    auto low = vector_view(lower);
    auto high = vector_view(upper);
    py::list outside;
    for (Eigen::Index i = 0; i < q.size(); ++i) {
        const double angle = q(i), q_min = limits(0, i), q_max = limits(1, i), speed = limits(2, i);
        if (!(q_min <= angle && angle <= q_max)) {  // also NaN
            if (!std::isfinite(angle)) throw py::value_error("q must be finite");
            outside.append(static_cast<py::ssize_t>(i));
        }
        low(i) = std::max(rate * (q_min - angle), -speed);
        high(i) = std::min(rate * (q_max - angle), speed);
    }
    return py::make_tuple(lower, upper, py::tuple(outside));
}

// (scale, limited, clipped): the largest s <= 1 with lower <= s dq <= upper over the joints outside
// the box by more than ``rounding``, those joints, and whether any joint was outside at all.
py::tuple scale_factor(const InArray& dq_in, const InArray& lower_in, const InArray& upper_in, double rounding) {
    const auto dq = vector_arg(dq_in, "dq", -1);
    const auto lower = vector_arg(lower_in, "lower", dq.size());
    const auto upper = vector_arg(upper_in, "upper", dq.size());
    double scale = 1.0;
    bool clipped = false;
    py::list limited;
    for (Eigen::Index i = 0; i < dq.size(); ++i) {
        const double rate = dq(i), low = lower(i), high = upper(i);
        if (rate > high) {
            if (rate > high + rounding) {
                limited.append(static_cast<py::ssize_t>(i));
                scale = std::min(scale, high / rate);
            }
            clipped = true;
        } else if (rate < low) {
            if (rate < low - rounding) {
                limited.append(static_cast<py::ssize_t>(i));
                scale = std::min(scale, low / rate);
            }
            clipped = true;
        }
    }
    return py::make_tuple(scale, py::tuple(limited), clipped);
}

// (held, outside): the joints within ``tolerance`` of a side of the box, and whether any dq_i is
// outside it by more than ``tolerance``.
py::tuple at_bounds(const InArray& dq_in, const InArray& lower_in, const InArray& upper_in, double tolerance) {
    const auto dq = vector_arg(dq_in, "dq", -1);
    const auto lower = vector_arg(lower_in, "lower", dq.size());
    const auto upper = vector_arg(upper_in, "upper", dq.size());
    bool outside = false;
    py::list held;
    for (Eigen::Index i = 0; i < dq.size(); ++i) {
        const double rate = dq(i), low = lower(i), high = upper(i);
        if (rate > high + tolerance || rate < low - tolerance) {
            outside = true;
        } else if (rate >= high - tolerance || rate <= low + tolerance) {
            held.append(static_cast<py::ssize_t>(i));
        }
    }
    return py::make_tuple(py::tuple(held), outside);
}

}  // namespace

void register_limits(pybind11::module_& m) {
    m.def("velocity_box", &velocity_box, py::arg("q"), py::arg("limits"), py::arg("rate"));
    m.def("scale_factor", &scale_factor, py::arg("dq"), py::arg("lower"), py::arg("upper"), py::arg("rounding"));
    m.def("at_bounds", &at_bounds, py::arg("dq"), py::arg("lower"), py::arg("upper"), py::arg("tolerance"));
}
