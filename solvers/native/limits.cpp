// The joint limits' velocity box and the safety layer's checks (solvers/limits.py).
//
// Compiled twins of the plain-Python references of the same names in solvers/limits.py
// (tests/solvers/test_twins.py compares them): every resolve of the service and every simulated
// control step calls them, and on a 7-vector the Python loops cost more than the resolve itself.
// The arithmetic is in the native:: cores (kernels.hpp), which the command step calls too.

#include "kernels.hpp"

#include <algorithm>
#include <cmath>

namespace native {

// The box max(rate (q_min - q), -v_max) <= theta_dot <= min(rate (q_max - q), v_max) per joint,
// and the joints whose q is outside [q_min, q_max]. ``limits`` is (3, n): rows q_min, q_max,
// v_max (+-inf where a joint has none). ``finite`` false (and the box unfinished) for a
// non-finite q.
Indices velocity_box_core(const ConstVectorMap& q, const ConstMatrixMap& limits, double rate, VectorMap lower,
                          VectorMap upper, bool& finite) {
    Indices outside;
    finite = true;
    for (Eigen::Index i = 0; i < q.size(); ++i) {
        const double angle = q(i), q_min = limits(0, i), q_max = limits(1, i), speed = limits(2, i);
        if (!(q_min <= angle && angle <= q_max)) {  // also NaN
            if (!std::isfinite(angle)) {
                finite = false;
                return outside;
            }
            outside.push_back(static_cast<long>(i));
        }
        lower(i) = std::max(rate * (q_min - angle), -speed);
        upper(i) = std::min(rate * (q_max - angle), speed);
    }
    return outside;
}

// The largest s <= 1 with lower <= s dq <= upper over the joints outside the box by more than
// ``rounding``, those joints, and whether any joint was outside at all.
ScaleFactor scale_factor_core(const ConstVectorMap& dq, const ConstVectorMap& lower, const ConstVectorMap& upper,
                              double rounding) {
    ScaleFactor out{1.0, {}, false};
    for (Eigen::Index i = 0; i < dq.size(); ++i) {
        const double rate = dq(i), low = lower(i), high = upper(i);
        if (rate > high) {
            if (rate > high + rounding) {
                out.limited.push_back(static_cast<long>(i));
                out.scale = std::min(out.scale, high / rate);
            }
            out.clipped = true;
        } else if (rate < low) {
            if (rate < low - rounding) {
                out.limited.push_back(static_cast<long>(i));
                out.scale = std::min(out.scale, low / rate);
            }
            out.clipped = true;
        }
    }
    return out;
}

// The joints within ``tolerance`` of a side of the box; ``outside``: some dq_i beyond it by more.
Indices at_bounds_core(const ConstVectorMap& dq, const ConstVectorMap& lower, const ConstVectorMap& upper,
                       double tolerance, bool& outside) {
    Indices held;
    outside = false;
    for (Eigen::Index i = 0; i < dq.size(); ++i) {
        const double rate = dq(i), low = lower(i), high = upper(i);
        if (rate > high + tolerance || rate < low - tolerance) {
            outside = true;
        } else if (rate >= high - tolerance || rate <= low + tolerance) {
            held.push_back(static_cast<long>(i));
        }
    }
    return held;
}

py::list float_list(const std::vector<double>& values) {
    py::list out(values.size());
    for (size_t i = 0; i < values.size(); ++i) out[i] = values[i];
    return out;
}

py::tuple indices_tuple(const Indices& indices) {
    py::tuple out(indices.size());
    for (size_t i = 0; i < indices.size(); ++i) out[i] = py::int_(indices[i]);
    return out;
}

}  // namespace native

namespace {

using namespace native;

// (lower, upper, outside); raises ValueError for a non-finite q.
py::tuple velocity_box(const InArray& q_in, const InArray& limits_in, double rate) {
    const auto limits = matrix_arg(limits_in, "limits");
    if (limits.rows() != 3) throw py::value_error("limits must have 3 rows (q_min, q_max, v_max)");
    const auto q = vector_arg(q_in, "q", limits.cols());
    auto lower = new_vector(q.size());
    auto upper = new_vector(q.size());
    bool finite = true;
    const Indices outside = velocity_box_core(q, limits, rate, vector_view(lower), vector_view(upper), finite);
    if (!finite) throw py::value_error("q must be finite");
    return py::make_tuple(lower, upper, indices_tuple(outside));
}

// (scale, limited, clipped)
py::tuple scale_factor(const InArray& dq_in, const InArray& lower_in, const InArray& upper_in, double rounding) {
    const auto dq = vector_arg(dq_in, "dq", -1);
    const ScaleFactor found = scale_factor_core(dq, vector_arg(lower_in, "lower", dq.size()),
                                                vector_arg(upper_in, "upper", dq.size()), rounding);
    return py::make_tuple(found.scale, indices_tuple(found.limited), found.clipped);
}

// (held, outside)
py::tuple at_bounds(const InArray& dq_in, const InArray& lower_in, const InArray& upper_in, double tolerance) {
    const auto dq = vector_arg(dq_in, "dq", -1);
    bool outside = false;
    const Indices held = at_bounds_core(dq, vector_arg(lower_in, "lower", dq.size()),
                                        vector_arg(upper_in, "upper", dq.size()), tolerance, outside);
    return py::make_tuple(indices_tuple(held), outside);
}

}  // namespace

void register_limits(pybind11::module_& m) {
    m.def("velocity_box", &velocity_box, py::arg("q"), py::arg("limits"), py::arg("rate"));
    m.def("scale_factor", &scale_factor, py::arg("dq"), py::arg("lower"), py::arg("upper"), py::arg("rounding"));
    m.def("at_bounds", &at_bounds, py::arg("dq"), py::arg("lower"), py::arg("upper"), py::arg("tolerance"));
}
