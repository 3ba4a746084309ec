// The slack QP in closed form on a one-dimensional kernel (solvers/resolvers/qp/line.py has the maths).
//
// The closed forms are native:: functions (kernels.hpp declares them) so that the command step
// (command_step.cpp) calls them without Python objects; the _native functions below convert
// arguments and results around them.

#include "kernels.hpp"

#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <utility>
#include <vector>

namespace native {

namespace {

// A stage leaves as its name (a str): comparing and hashing pybind11 enum objects in Python
// costs more than the closed-form solve itself, a str is looked up at dict speed.
const char* stage_name(LineStage stage) { return stage == LineStage::hard ? "hard" : "slack"; }

// The keep sign policy for one joint: the compiled twin of solvers.resolvers.qp.signs.keep_signs
// (the reference; the tests compare the two). +1 / -1 is the side of the floor joint i takes.
bool keep_positive(double now, double reference, double stribeck_velocity, double zero) {
    // clear of the band: stay on the side it moves on; inside it: the side of J^+ x_dot, +1 when ~0
    return now >= stribeck_velocity || (now > -stribeck_velocity && reference >= -zero);
}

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

struct Interval {
    double lo, hi;
};

// Where every joint of p + z n is within lower_i <= theta_dot_i <= upper_i (lo > hi: nowhere).
Interval speed_box(const ConstVectorMap& normal, const ConstVectorMap& particular, const ConstVectorMap& lower,
                   const ConstVectorMap& upper, double still_joint, bool with_still_joints) {
    Interval box{-kInf, kInf};
    for (Eigen::Index i = 0; i < normal.size(); ++i) {
        const double n_i = normal(i), p_i = particular(i);
        if (std::abs(n_i) <= still_joint) {
            if (with_still_joints && !(lower(i) <= p_i && p_i <= upper(i))) return Interval{kInf, -kInf};
            continue;
        }
        const double a = (lower(i) - p_i) / n_i, b = (upper(i) - p_i) / n_i;
        box.lo = std::max(box.lo, std::min(a, b));
        box.hi = std::min(box.hi, std::max(a, b));
    }
    return box;
}

// The band-free intervals of p + z n: solvers.band.line_intervals' sweep (each joint's clear
// sides as z intervals, clipped to the speed box; sort the endpoints, openings first at a tie;
// where the counter covers every joint, the set is band-free).
std::vector<Interval> band_intervals(const ConstVectorMap& normal, const ConstVectorMap& particular,
                                     const ConstVectorMap& lower, const ConstVectorMap& upper, double floor,
                                     double still_joint) {
    std::vector<Interval> out;
    const Interval box = speed_box(normal, particular, lower, upper, still_joint, true);
    if (!(box.lo <= box.hi)) return out;  // some joint is beyond its limits wherever z is
    std::vector<std::pair<double, int>> events;  // (z, 0 opens / 1 closes)
    const auto n = normal.size();
    events.reserve(static_cast<size_t>(4 * n));
    Eigen::Index needed = 0;
    for (Eigen::Index i = 0; i < n; ++i) {
        const double n_i = normal(i), p_i = particular(i);
        const Interval sides[2] = {{std::max(floor, lower(i)), upper(i)}, {lower(i), std::min(-floor, upper(i))}};
        if (std::abs(n_i) <= still_joint) {  // clear for every z or for none
            bool clear = false;
            for (const Interval& side : sides) clear = clear || (side.lo <= p_i && p_i <= side.hi);
            if (!clear) return out;
            continue;
        }
        ++needed;
        for (const Interval& side : sides) {
            if (!(side.lo <= side.hi)) continue;
            const double a = (side.lo - p_i) / n_i, b = (side.hi - p_i) / n_i;
            const double lo = std::max(std::min(a, b), box.lo), hi = std::min(std::max(a, b), box.hi);
            if (lo > hi) continue;
            events.emplace_back(lo, 0);
            events.emplace_back(hi, 1);
        }
    }
    if (needed == 0) {
        out.push_back(box);
        return out;
    }
    std::sort(events.begin(), events.end());
    Eigen::Index count = 0;
    double start = kNaN;
    for (const auto& [z, kind] : events) {
        if (kind == 0) {
            if (++count == needed) start = z;
        } else {
            if (count == needed && !std::isnan(start)) {
                out.push_back({start, z});
                start = kNaN;
            }
            --count;
        }
    }
    return out;
}

double point_in(const Interval& interval) {
    const bool lo = std::isfinite(interval.lo), hi = std::isfinite(interval.hi);
    if (lo && hi) return 0.5 * (interval.lo + interval.hi);
    if (lo) return interval.lo + 1.0;
    if (hi) return interval.hi - 1.0;
    return 0.0;
}

double distance_to(double z, const Interval& interval) {
    return z < interval.lo ? interval.lo - z : (z > interval.hi ? z - interval.hi : 0.0);
}

// constraints.slew_bounds: the z with |p_i + n_i z - theta_dot_now,i| <= reach for every moving
// joint; |z - z_now| <= reach where the task's own change leaves none.
Interval slew_interval(double z_now, const ConstVectorMap& normal, const ConstVectorMap& particular,
                       const ConstVectorMap& current, double reach, double still_joint) {
    double lo = -kInf, hi = kInf;
    for (Eigen::Index i = 0; i < normal.size(); ++i) {
        const double n_i = normal(i);
        if (std::abs(n_i) <= still_joint) continue;
        const double a = (current(i) - reach - particular(i)) / n_i, b = (current(i) + reach - particular(i)) / n_i;
        lo = std::max(lo, std::min(a, b));
        hi = std::min(hi, std::max(a, b));
    }
    if (lo > hi) return Interval{z_now - reach, z_now + reach};
    return Interval{lo, hi};
}

// intervals.slew: z held to slew_interval (unchanged for reach = inf).
double slew_core(double z, double z_now, const ConstVectorMap& normal, const ConstVectorMap& particular,
                 const ConstVectorMap& current, double reach, double still_joint) {
    if (std::isinf(reach)) return z;
    const Interval bounds = slew_interval(z_now, normal, particular, current, reach, still_joint);
    return std::min(std::max(z, bounds.lo), bounds.hi);
}

}  // namespace

// The minimiser z along n of one stage (no stage: the first feasible of hard and slack), within
// ``window`` (the box and the slew, constraints.QpConstraints.window). signs empty: chosen by the
// keep policy in the same pass.
LineSolution solve_line_core(const ConstVectorMap& normal, const ConstVectorMap& particular,
                             const ConstVectorMap& current, const double* given_signs,
                             const LineParameters& p, Window window, std::optional<LineStage> stage) {
    const double vs = p.stribeck_velocity;
    const double floor = p.floor;
    const double linear_weight = p.slack_linear_weight * vs;  // w_1 per rad/s of slack
    const double quadratic_weight = p.slack_quadratic_weight;
    const double zero = p.zero_fraction * vs;
    const auto n = normal.size();
    LineSolution out{LineStage::hard, kNaN, std::vector<double>(static_cast<size_t>(n))};
    double c = 0.0;
    double lo = -kInf, hi = kInf;  // the floors' interval (hard stage)
    const double box_lo = window.lo, box_hi = window.hi;  // both stages
    bool floors_possible = true;
    double curvature = 0.0, offset = 0.0;  // slacks active at z -> -inf: sum alpha^2, alpha (w_1 + w_2 r)
    std::vector<Event> events;
    events.reserve(static_cast<size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) {
        const double n_i = normal(i), p_i = particular(i), now = current(i);
        bool positive;
        if (given_signs == nullptr) {  // keep: sign of theta_dot_now when clear of the band, else of p
            positive = keep_positive(now, p_i, vs, zero);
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
    }
    c *= p.continuity_weight;
    const double a = 1.0 + p.continuity_weight;
    const bool box_possible = box_lo <= box_hi;
    if (stage != LineStage::slack) {
        if (lo < box_lo) lo = box_lo;
        if (hi > box_hi) hi = box_hi;
        if (floors_possible && box_possible && lo <= hi) {
            const double z = c / a;
            out.stage = LineStage::hard;
            out.z = z < lo ? lo : (z > hi ? hi : z);
            return out;
        }
        if (stage == LineStage::hard) {
            out.stage = LineStage::hard;
            return out;
        }
    }
    out.stage = LineStage::slack;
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

// theta_dot = p + z n, checked (the tolerances of qp/verify.py: the task, the floors with their
// slack, the box lower <= theta_dot <= upper; lower and upper nullptr: no box), with its slack and
// objective.
LineAnswer line_answer_core(const ConstMatrixMap& jac, const ConstVectorMap& twist, const ConstVectorMap& normal,
                            const ConstVectorMap& particular, const ConstVectorMap& current,
                            const double* lower, const double* upper,
                            const std::vector<double>& signs, LineStage stage, double z, const LineParameters& p,
                            double floor_tolerance, double residual_tolerance) {
    const double vs = p.stribeck_velocity;
    const double tolerance = floor_tolerance * vs;
    const double floor = p.floor;
    const double lowest = floor - tolerance;
    const auto n = normal.size();
    LineAnswer out{false, Vector(n), std::vector<double>(static_cast<size_t>(n), 0.0), 0.0};
    auto& dq = out.dq;
    double continuity = 0.0, total = 0.0, squares = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) {
        const double d = particular(i) + normal(i) * z;
        const double sign = signs[static_cast<size_t>(i)];
        double e = 0.0;
        if (stage != LineStage::hard) {
            e = floor - sign * d;  // the slack that makes the floor hold
            if (!(e <= tolerance)) {  // active slack (NaN goes here and fails below)
                total += e;
                squares += e * e;
            } else {  // floor held, or short by rounding only
                e = 0.0;
            }
        }
        if (!(sign * d + e >= lowest)) return out;  // NaN fails too
        if (lower != nullptr && !(lower[i] - tolerance <= d && d <= upper[i] + tolerance)) return out;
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

// Compiled twin of solvers.resolvers.qp.constraints.line_window: the z the box leaves (lower and
// upper nullptr: no box), and within it the slew around ``current`` (reach inf: none; the nearest
// box point when the two do not meet). lo > hi: the box leaves no z.
Window line_window_core(const ConstVectorMap& normal, const ConstVectorMap& particular, const ConstVectorMap& current,
                        const double* lower, const double* upper, double reach) {
    constexpr double still_joint = 1e-12;  // solvers.band.STILL_JOINT
    const auto n = normal.size();
    Interval box{-kInf, kInf};
    if (lower != nullptr) {
        box = speed_box(normal, particular, ConstVectorMap(lower, n), ConstVectorMap(upper, n), still_joint, true);
    }
    if (std::isinf(reach) || box.lo > box.hi) return Window{box.lo, box.hi};
    double z_now = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) z_now += normal(i) * (current(i) - particular(i));
    const Interval slew = slew_interval(z_now, normal, particular, current, reach, still_joint);
    if (slew.hi < box.lo) return Window{box.lo, box.lo};
    if (slew.lo > box.hi) return Window{box.hi, box.hi};
    return Window{std::max(slew.lo, box.lo), std::min(slew.hi, box.hi)};
}


// Compiled twin of solvers.resolvers.qp.intervals.choose_interval: the band-free interval chosen
// and z in it, or none when p + z n has no band-free interval within the box.
std::optional<IntervalChoice> choose_interval_core(const ConstVectorMap& normal, const ConstVectorMap& particular,
                                                   const ConstVectorMap& current, const ConstVectorMap& lower,
                                                   const ConstVectorMap& upper, double stribeck_velocity,
                                                   double floor, double continuity_weight, double reach) {
    constexpr double still_joint = 1e-12;  // solvers.band.STILL_JOINT
    const auto n = normal.size();
    const std::vector<Interval> intervals = band_intervals(normal, particular, lower, upper, floor, still_joint);
    if (intervals.empty()) return std::nullopt;
    double z_now = 0.0;
    for (Eigen::Index i = 0; i < n; ++i) z_now += normal(i) * (current(i) - particular(i));
    // the pattern of theta_dot_now's sides (keep's reading): its interval is kept when it is nearest too
    auto own_pattern = [&](const Interval& interval) {
        const double middle = point_in(interval);
        for (Eigen::Index i = 0; i < n; ++i) {
            const double now = current(i);
            const bool own = now >= stribeck_velocity || (now > -stribeck_velocity && particular(i) >= 0.0);
            if ((particular(i) + normal(i) * middle >= 0.0) != own) return false;
        }
        return true;
    };
    const Interval* nearest = nullptr;
    const Interval* kept = nullptr;
    double nearest_distance = kInf, kept_distance = kInf;
    for (const Interval& interval : intervals) {
        const double distance = distance_to(z_now, interval);
        if (distance < nearest_distance) {
            nearest = &interval;
            nearest_distance = distance;
        }
        if (own_pattern(interval)) {
            kept = &interval;
            kept_distance = distance;
        }
    }
    const Interval chosen = (kept != nullptr && kept_distance <= nearest_distance) ? *kept : *nearest;
    const double middle = point_in(chosen);
    std::vector<double> signs(static_cast<size_t>(n));
    for (Eigen::Index i = 0; i < n; ++i) {
        signs[static_cast<size_t>(i)] = particular(i) + normal(i) * middle >= 0.0 ? 1.0 : -1.0;
    }
    const double target = continuity_weight * z_now / (1.0 + continuity_weight);
    double z = slew_core(std::min(std::max(target, chosen.lo), chosen.hi), z_now, normal, particular, current, reach,
                         still_joint);
    const Interval box = speed_box(normal, particular, lower, upper, still_joint, false);
    z = std::min(std::max(z, box.lo), box.hi);  // the limits win
    const bool inside = chosen.lo <= z && z <= chosen.hi;
    return IntervalChoice{chosen.lo, chosen.hi, std::move(signs), z_now, z, inside, static_cast<long>(intervals.size())};
}

}  // namespace native

namespace {

using namespace native;

LineParameters line_parameters(const py::tuple& values) {
    if (values.size() != 7) throw py::value_error("line parameters must be a 7-tuple");
    return LineParameters{values[0].cast<double>(), values[1].cast<double>(), values[2].cast<double>(),
                          values[3].cast<double>(), values[4].cast<double>(), values[5].cast<double>(),
                          values[6].cast<double>()};
}

// sigma from None (nullptr: the keep policy) or a vector of n floats, held alive by ``holder``.
const double* optional_signs(const py::object& signs_in, InArray& holder, py::ssize_t n) {
    if (signs_in.is_none()) return nullptr;
    holder = InArray::ensure(signs_in);
    if (!holder) throw py::value_error("signs must be a vector of floats");
    return vector_arg(holder, "signs", n).data();
}

py::array_t<double> to_array(const Vector& values) {
    auto out = new_vector(values.size());
    vector_view(out) = values;
    return out;
}


// (stage, z or None, signs list) for the given stage (None: the first feasible of hard and slack).
py::tuple solve_line(const InArray& normal_in, const InArray& particular_in, const InArray& current_in,
                     const py::object& signs_in, const py::tuple& parameters, std::pair<double, double> window,
                     std::optional<LineStage> stage) {
    const auto normal = vector_arg(normal_in, "normal", -1);
    const auto n = normal.size();
    const auto particular = vector_arg(particular_in, "particular", n);
    const auto current = vector_arg(current_in, "current", n);
    InArray signs_array;
    const double* signs = optional_signs(signs_in, signs_array, n);
    const LineSolution solution = solve_line_core(normal, particular, current, signs, line_parameters(parameters),
                                                  Window{window.first, window.second}, stage);
    py::object z = std::isnan(solution.z) ? py::object(py::none()) : py::object(py::float_(solution.z));
    return py::make_tuple(stage_name(solution.stage), z, float_list(solution.signs));
}

struct LaneVectors {
    ConstMatrixMap jac;
    ConstVectorMap twist, normal, particular, current;
    const double* lower;  // nullptr: no box
    const double* upper;
};

// A vector of n floats, or nullptr for None (held alive by ``holder``).
const double* optional_vector(const py::object& values, InArray& holder, const char* name, py::ssize_t n) {
    if (values.is_none()) return nullptr;
    holder = InArray::ensure(values);
    if (!holder) throw py::value_error(std::string(name) + " must be a vector of floats");
    return vector_arg(holder, name, n).data();
}

// J (m, n), x_dot (m), n, p, theta_dot_now and the box (n each, or None both), shapes checked.
LaneVectors lane_vectors(const InArray& jacobian_in, const InArray& twist_in, const InArray& normal_in,
                         const InArray& particular_in, const InArray& current_in, const py::object& lower_in,
                         const py::object& upper_in, InArray& lower_holder, InArray& upper_holder) {
    const auto jac = matrix_arg(jacobian_in, "jacobian");
    const auto n = jac.cols();
    const double* lower = optional_vector(lower_in, lower_holder, "lower", n);
    const double* upper = optional_vector(upper_in, upper_holder, "upper", n);
    if ((lower == nullptr) != (upper == nullptr)) throw py::value_error("lower and upper: both vectors or both None");
    return LaneVectors{jac, vector_arg(twist_in, "twist", jac.rows()), vector_arg(normal_in, "normal", n),
                       vector_arg(particular_in, "particular", n), vector_arg(current_in, "current", n), lower, upper};
}

// (dq, slack list, objective) or None when the answer fails a check.
py::object line_answer(const InArray& jacobian_in, const InArray& twist_in, const InArray& normal_in,
                       const InArray& particular_in, const InArray& current_in, const py::object& lower_in,
                       const py::object& upper_in, const InArray& signs_in, LineStage stage, double z,
                       const py::tuple& parameters, double floor_tolerance, double residual_tolerance) {
    InArray lower_holder, upper_holder;
    const LaneVectors v = lane_vectors(jacobian_in, twist_in, normal_in, particular_in, current_in, lower_in, upper_in,
                                       lower_holder, upper_holder);
    const auto& [jac, twist, normal, particular, current, lower, upper] = v;
    const auto n = jac.cols();
    const auto signs_map = vector_arg(signs_in, "signs", n);
    const std::vector<double> signs(signs_map.data(), signs_map.data() + n);
    LineAnswer answer = line_answer_core(jac, twist, normal, particular, current, lower, upper, signs, stage, z,
                                         line_parameters(parameters), floor_tolerance, residual_tolerance);
    if (!answer.ok) return py::none();
    return py::make_tuple(to_array(answer.dq), float_list(answer.slack), answer.objective);
}

// The fast lane: solve_line (first feasible stage) then line_answer. None when the lane cannot
// answer (slack stage infeasible, or a failed check); else (stage, dq, slack list, signs list of
// +-1 ints, objective).
py::object qp_lane(const InArray& jacobian_in, const InArray& twist_in, const InArray& normal_in,
                   const InArray& particular_in, const InArray& current_in, const py::object& lower_in,
                   const py::object& upper_in, const py::object& signs_in, const py::tuple& parameters,
                   std::pair<double, double> window, double floor_tolerance, double residual_tolerance) {
    InArray lower_holder, upper_holder;
    const LaneVectors v = lane_vectors(jacobian_in, twist_in, normal_in, particular_in, current_in, lower_in, upper_in,
                                       lower_holder, upper_holder);
    const auto& [jac, twist, normal, particular, current, lower, upper] = v;
    const auto n = jac.cols();
    InArray signs_array;
    const double* signs = optional_signs(signs_in, signs_array, n);
    const LineParameters p = line_parameters(parameters);
    const LineSolution solution = solve_line_core(normal, particular, current, signs, p,
                                                  Window{window.first, window.second}, std::nullopt);
    if (std::isnan(solution.z)) return py::none();
    LineAnswer answer = line_answer_core(jac, twist, normal, particular, current, lower, upper, solution.signs,
                                         solution.stage,
                                         solution.z, p, floor_tolerance, residual_tolerance);
    if (!answer.ok) return py::none();
    py::list sign_ints(static_cast<size_t>(n));
    for (size_t i = 0; i < static_cast<size_t>(n); ++i) sign_ints[i] = solution.signs[i] > 0.0 ? 1 : -1;
    return py::make_tuple(stage_name(solution.stage), to_array(answer.dq), float_list(answer.slack), sign_ints,
                          answer.objective);
}

// sigma (n,) of +-1.0 by the keep policy, for theta_dot_now and J^+ x_dot.
py::array_t<double> keep_signs(const InArray& dq_now_in, const InArray& particular_in, double stribeck_velocity,
                               double zero_fraction) {
    const auto dq_now = vector_arg(dq_now_in, "dq_now", -1);
    const auto particular = vector_arg(particular_in, "particular", dq_now.size());
    const double zero = zero_fraction * stribeck_velocity;
    auto out = new_vector(dq_now.size());
    auto signs = vector_view(out);
    for (Eigen::Index i = 0; i < dq_now.size(); ++i) {
        signs(i) = keep_positive(dq_now(i), particular(i), stribeck_velocity, zero) ? 1.0 : -1.0;
    }
    return out;
}

// Compiled twin of solvers.resolvers.qp.constraints.line_window (same arguments): (lo, hi).
py::tuple line_window(const InArray& normal_in, const InArray& particular_in, const InArray& current_in,
                      const py::object& lower_in, const py::object& upper_in, double reach) {
    const auto normal = vector_arg(normal_in, "normal", -1);
    const auto n = normal.size();
    const auto particular = vector_arg(particular_in, "particular", n);
    const auto current = vector_arg(current_in, "current", n);
    InArray lower_holder, upper_holder;
    const double* lower = optional_vector(lower_in, lower_holder, "lower", n);
    const double* upper = optional_vector(upper_in, upper_holder, "upper", n);
    if ((lower == nullptr) != (upper == nullptr)) throw py::value_error("lower and upper: both vectors or both None");
    const Window window = line_window_core(normal, particular, current, lower, upper, reach);
    return py::make_tuple(window.lo, window.hi);
}

// Compiled twin of solvers.resolvers.qp.intervals.choose_interval (same arguments): None, or
// (lo, hi, signs list, z_now, z, inside, count).
py::object choose_interval(const InArray& normal_in, const InArray& particular_in, const InArray& current_in,
                           const InArray& lower_in, const InArray& upper_in, double stribeck_velocity, double floor,
                           double continuity_weight, double reach) {
    const auto normal = vector_arg(normal_in, "normal", -1);
    const auto n = normal.size();
    const std::optional<IntervalChoice> choice = choose_interval_core(
        normal, vector_arg(particular_in, "particular", n), vector_arg(current_in, "current", n),
        vector_arg(lower_in, "lower", n), vector_arg(upper_in, "upper", n), stribeck_velocity, floor,
        continuity_weight, reach);
    if (!choice) return py::none();
    return py::make_tuple(choice->lo, choice->hi, float_list(choice->signs), choice->z_now, choice->z, choice->inside,
                          static_cast<py::ssize_t>(choice->count));
}

}  // namespace

void register_qp_line(pybind11::module_& m) {
    py::enum_<LineStage>(m, "LineStage", "The QP stages with a closed form on a 1-D kernel (qp.problem.Stage).")
        .value(stage_name(LineStage::hard), LineStage::hard)
        .value(stage_name(LineStage::slack), LineStage::slack);
    m.def("keep_signs", &keep_signs, py::arg("dq_now"), py::arg("particular"), py::arg("stribeck_velocity"),
          py::arg("zero_fraction"), "Compiled twin of solvers.resolvers.qp.signs.keep_signs.");
    m.def("solve_line", &solve_line, py::arg("normal"), py::arg("particular"), py::arg("current"),
          py::arg("signs"), py::arg("parameters"), py::arg("window"), py::arg("stage"));
    m.def("line_answer", &line_answer, py::arg("jacobian"), py::arg("twist"), py::arg("normal"),
          py::arg("particular"), py::arg("current"), py::arg("lower"), py::arg("upper"), py::arg("signs"),
          py::arg("stage"), py::arg("z"), py::arg("parameters"), py::arg("floor_tolerance"),
          py::arg("residual_tolerance"));
    m.def("qp_lane", &qp_lane, py::arg("jacobian"), py::arg("twist"), py::arg("normal"), py::arg("particular"),
          py::arg("current"), py::arg("lower"), py::arg("upper"), py::arg("signs"), py::arg("parameters"),
          py::arg("window"), py::arg("floor_tolerance"), py::arg("residual_tolerance"));
    m.def("line_window", &line_window, py::arg("normal"), py::arg("particular"), py::arg("current"),
          py::arg("lower"), py::arg("upper"), py::arg("reach"),
          "Compiled twin of solvers.resolvers.qp.constraints.line_window.");
    m.def("choose_interval", &choose_interval, py::arg("normal"), py::arg("particular"), py::arg("current"),
          py::arg("lower"), py::arg("upper"), py::arg("stribeck_velocity"), py::arg("floor"),
          py::arg("continuity_weight"), py::arg("reach"),
          "Compiled twin of solvers.resolvers.qp.intervals.choose_interval.");
}
