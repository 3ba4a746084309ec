// One control step of solvers.stepping.CommandStepper, compiled (command_step.hpp says which).

#include "command_step.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>

namespace native {

namespace {

using Clock = std::chrono::steady_clock;

constexpr double kLargest = std::numeric_limits<double>::max();  // resolvers.base._LARGEST

double microseconds_since(Clock::time_point start) {
    return std::chrono::duration<double, std::micro>(Clock::now() - start).count();
}

Indices sorted_union(const Indices& a, const Indices& b) {
    Indices out(a);
    out.insert(out.end(), b.begin(), b.end());
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
}

// What a resolver returned (resolvers.task.Resolution) before resolve() checked it.
struct Resolution {
    Vector dq;
    StepStatus status;
    Indices limited;
    PartReport report;
};

// The joints whose floor side lies beyond the box (qp/answers.limit_notes' second note).
Indices floor_beyond_limits(const std::vector<double>& signs, const Vector& lower, const Vector& upper, double floor) {
    Indices beyond;
    for (size_t i = 0; i < signs.size(); ++i) {
        const auto j = static_cast<Eigen::Index>(i);
        if ((signs[i] > 0.0 && upper(j) < floor) || (signs[i] < 0.0 && lower(j) > -floor)) {
            beyond.push_back(static_cast<long>(i));
        }
    }
    return beyond;
}

// The lane's checked answer as a Resolution: ``degraded`` when it has notes (slack, a held bound,
// a floor beyond the limits), its limited joints those held at a bound (qp/lanes.py).
Resolution lane_resolution(LineAnswer& answer, bool interval, LineStage stage, const std::vector<double>& signs,
                           const StepConfig& config, const StepWork& work) {
    const double vs = config.line.stribeck_velocity;
    PartReport report;
    report.lane = true;
    report.interval = interval;
    report.stage = stage;
    report.objective = answer.objective;
    for (size_t i = 0; i < signs.size(); ++i) report.signs.push_back(signs[i] > 0.0 ? 1.0 : -1.0);
    if (interval || stage == LineStage::slack) {  // the closed form's hard stage has no slack note
        for (size_t i = 0; i < answer.slack.size(); ++i) {
            if (answer.slack[i] > 0.0) report.active.push_back(static_cast<long>(i));
        }
    }
    bool outside = false;
    report.held = at_bounds_core(view(answer.dq), view(work.lower), view(work.upper), config.floor_tolerance * vs,
                                 outside);
    report.beyond = floor_beyond_limits(report.signs, work.lower, work.upper, config.line.floor);
    report.slack = std::move(answer.slack);
    const bool noted = !report.active.empty() || !report.held.empty() || !report.beyond.empty();
    Indices held = report.held;
    return Resolution{std::move(answer.dq), noted ? StepStatus::degraded : StepStatus::ok, std::move(held),
                      std::move(report)};
}

// lanes.IntervalLane (task_tolerance null): the interval chosen, or keep's signs and the slack
// stage's minimiser where no band-free interval exists, checked by line_answer.
std::optional<Resolution> interval_lane(const StepConfig& config, const ConstMatrixMap& jac,
                                        const ConstVectorMap& twist, const ConstVectorMap& normal,
                                        const ConstVectorMap& particular, const ConstVectorMap& dq_now,
                                        const StepWork& work, double reach) {
    const LineParameters& p = config.line;
    std::optional<IntervalChoice> choice = choose_interval_core(normal, particular, dq_now, view(work.lower),
                                                                view(work.upper), p.stribeck_velocity, p.floor,
                                                                p.continuity_weight, reach);
    if (!choice) {  // nowhere clear (IntervalLane._nowhere_clear)
        const Window window = line_window_core(normal, particular, dq_now, work.lower.data(), work.upper.data(), reach);
        LineSolution solution = solve_line_core(normal, particular, dq_now, nullptr, p, window, LineStage::slack);
        if (std::isnan(solution.z)) return std::nullopt;
        choice = IntervalChoice{kNaN, kNaN, std::move(solution.signs), kNaN, solution.z, false, 0};
    }
    const LineStage stage = choice->inside ? LineStage::hard : LineStage::slack;
    LineAnswer answer = line_answer_core(jac, twist, normal, particular, dq_now, work.lower.data(), work.upper.data(),
                                         choice->signs, stage, choice->z, p, config.floor_tolerance,
                                         config.residual_tolerance);
    if (!answer.ok) return std::nullopt;
    return lane_resolution(answer, true, stage, choice->signs, config, work);
}

// lanes.ClosedFormLane: keep's signs and the first feasible closed-form stage in the window.
std::optional<Resolution> closed_form_lane(const StepConfig& config, const ConstMatrixMap& jac,
                                           const ConstVectorMap& twist, const ConstVectorMap& normal,
                                           const ConstVectorMap& particular, const ConstVectorMap& dq_now,
                                           const StepWork& work, double reach) {
    const Window window = line_window_core(normal, particular, dq_now, work.lower.data(), work.upper.data(), reach);
    const LineSolution solution = solve_line_core(normal, particular, dq_now, nullptr, config.line, window,
                                                  std::nullopt);
    if (std::isnan(solution.z)) return std::nullopt;
    LineAnswer answer = line_answer_core(jac, twist, normal, particular, dq_now, work.lower.data(), work.upper.data(),
                                         solution.signs, solution.stage, solution.z, config.line,
                                         config.floor_tolerance, config.residual_tolerance);
    if (!answer.ok) return std::nullopt;
    return lane_resolution(answer, false, solution.stage, solution.signs, config, work);
}

// resolve()'s checks, safety layer and status policy (resolvers/base.py: _checked, _safety_layer,
// _status_policy) on a resolver's answer, with the bounds of ``work``; what they did goes into the
// answer's report of that call (``plain_part``: the plain J^+ x_dot call, else the optimising one).
StepAnswer checked(const StepConfig& config, const ConstMatrixMap& jac, const ConstVectorMap& twist,
                   Resolution resolution, const StepWork& work, bool plain_part) {
    const double vs = config.line.stribeck_velocity;
    const double floor = vs * (1.0 - config.floor_tolerance);
    StepAnswer out;
    out.dq = std::move(resolution.dq);
    out.status = resolution.status;
    out.limited = std::move(resolution.limited);
    (plain_part ? out.has_plain : out.has_optimised) = true;
    PartReport& report = plain_part ? out.plain : out.optimised;
    report = std::move(resolution.report);
    Diagnosis diagnosis = diagnose_core(jac, twist, view(out.dq), floor);
    bool withheld = !diagnosis.finite;
    report.non_finite = withheld;
    if (!withheld) {
        const ScaleFactor scaling = scale_factor_core(view(out.dq), view(work.lower), view(work.upper),
                                                      config.floor_tolerance * vs);
        if (scaling.clipped) {
            const double scale = std::max(0.0, scaling.scale);
            for (Eigen::Index i = 0; i < out.dq.size(); ++i) {
                out.dq(i) = std::min(std::max(scale * out.dq(i), work.lower(i)), work.upper(i));
            }
            if (scale < 1.0) {
                report.scale = scale;
                report.scaled = scaling.limited;
                out.limit_scale *= scale;
                out.limited = sorted_union(out.limited, scaling.limited);
                diagnosis = diagnose_core(jac, twist, view(out.dq), floor);
                if (scale > 0.0) {
                    if (out.status == StepStatus::ok) out.status = StepStatus::degraded;
                } else {
                    withheld = true;
                }
            }
        }
    }
    if ((!out.limited.empty() || out.limit_scale < 1.0) && out.status == StepStatus::ok) {
        out.status = StepStatus::degraded;
    }
    if (!withheld && !(diagnosis.residual <= kLargest)) {
        withheld = true;
        report.overflow = true;
    }
    if (withheld) {
        out.status = StepStatus::failed;
        out.dq.setZero();
        diagnosis = diagnose_core(jac, twist, view(out.dq), floor);
        if (!(diagnosis.residual <= kLargest)) diagnosis.residual = kLargest;
    }
    out.residual = diagnosis.residual;
    out.min_abs = diagnosis.min_abs;
    out.below = std::move(diagnosis.below);
    return out;
}

// stepping.blend: w theta_dot_opt + (1 - w) J^+ x_dot with the diagnostics of that command.
StepAnswer blend(const StepConfig& config, const ConstMatrixMap& jac, const ConstVectorMap& twist,
                 StepAnswer optimised, const StepAnswer& plain, double weight) {
    if (optimised.status == StepStatus::failed || plain.status == StepStatus::failed) {
        // the failed part's zero command, with that part's diagnostics
        if (optimised.status != StepStatus::failed) {
            optimised.residual = plain.residual;
            optimised.min_abs = plain.min_abs;
            optimised.below = plain.below;
        }
        optimised.dq.setZero();
        optimised.status = StepStatus::failed;
    } else {
        for (Eigen::Index i = 0; i < optimised.dq.size(); ++i) {
            optimised.dq(i) = weight * optimised.dq(i) + (1.0 - weight) * plain.dq(i);
        }
        const bool degraded = optimised.status == StepStatus::degraded || plain.status == StepStatus::degraded;
        optimised.status = degraded ? StepStatus::degraded : StepStatus::ok;
        Diagnosis diagnosis = diagnose_core(jac, twist, view(optimised.dq),
                                            config.line.stribeck_velocity * (1.0 - config.floor_tolerance));
        optimised.residual = diagnosis.residual;
        optimised.min_abs = diagnosis.min_abs;
        optimised.below = std::move(diagnosis.below);
    }
    optimised.solve_us += plain.solve_us;
    optimised.limited = sorted_union(optimised.limited, plain.limited);
    optimised.limit_scale = std::min(optimised.limit_scale, plain.limit_scale);
    optimised.plain = plain.plain;
    optimised.has_plain = true;
    return optimised;
}

}  // namespace

StepConfig step_config(const py::tuple& values) {
    if (values.size() != 9) throw py::value_error("step config must be a 9-tuple");
    const auto line = values[1].cast<py::tuple>();
    if (line.size() != 7) throw py::value_error("line parameters must be a 7-tuple");
    const int policy = values[0].cast<int>();
    if (policy < 0 || policy > 2) throw py::value_error("policy must be 0 (pinv), 1 (interval) or 2 (keep)");
    return StepConfig{static_cast<StepPolicy>(policy),
                      LineParameters{line[0].cast<double>(), line[1].cast<double>(), line[2].cast<double>(),
                                     line[3].cast<double>(), line[4].cast<double>(), line[5].cast<double>(),
                                     line[6].cast<double>()},
                      values[2].cast<double>(), values[3].cast<double>(), values[4].cast<double>(),
                      values[5].cast<double>(), values[6].cast<double>(), values[7].cast<double>(),
                      values[8].cast<double>()};
}

bool command_step(const StepConfig& config, const ConstMatrixMap& jac, const ConstVectorMap& twist,
                  const ConstVectorMap& q, const ConstMatrixMap& limits, const ConstVectorMap& dq_now, double weight,
                  StepWork& work, StepAnswer& out) {
    const auto n = jac.cols();
    // an empty or non-finite J: the Python step's LinAlgError and failed answer
    if (jac.rows() == 0 || n == 0 || !jac.allFinite()) return false;
    work.lower.resize(n);
    work.upper.resize(n);
    bool finite = true;
    const Indices outside = velocity_box_core(q, limits, config.rate, VectorMap(work.lower.data(), n),
                                              VectorMap(work.upper.data(), n), finite);
    if (!finite || !outside.empty()) return false;  // the Python stepper's error or failed answer
    const auto start = Clock::now();
    if (!minimum_norm_qr_core(jac, twist, config.singular_threshold, work.pinv)) return false;  // SVD route
    const double pinv_us = microseconds_since(start);
    const ConstVectorMap particular = view(work.pinv.particular);
    // As the Python stepper: optimise where w > 0 (NaN is not), blend where w < 1 as well.
    const bool optimising = weight > 0.0;
    StepAnswer plain;
    if (!optimising || weight < 1.0 || config.policy == StepPolicy::pinv) {
        const auto started = Clock::now();
        plain = checked(config, jac, twist, Resolution{work.pinv.particular, StepStatus::ok, {}, {}}, work, true);
        plain.solve_us = pinv_us + microseconds_since(started);
    }
    if (!optimising) {
        out = std::move(plain);
        out.sigma_min = work.pinv.sigma_min;
        return true;
    }
    StepAnswer optimised;
    if (config.policy == StepPolicy::pinv) {
        optimised = plain;  // pinv optimises nothing: its answer is J^+ x_dot inside the window too
        optimised.optimised = std::move(optimised.plain);
        optimised.plain = PartReport{};
        optimised.has_optimised = true;
        optimised.has_plain = false;
    } else {
        if (work.pinv.kernel.rows() != 1) return false;  // the lanes need a one-dimensional kernel
        const auto started = Clock::now();
        const ConstVectorMap normal(work.pinv.kernel.data(), n);
        const double reach = config.max_acceleration * config.period;  // inf: no slew bound
        std::optional<Resolution> lane;
        if (config.policy == StepPolicy::interval) {
            lane = interval_lane(config, jac, twist, normal, particular, dq_now, work, reach);
        }
        if (!lane) lane = closed_form_lane(config, jac, twist, normal, particular, dq_now, work, reach);
        if (!lane) return false;  // the general path (qp/resolver.py) answers
        // a lane answer slower than the time limit is rejected (QpResolver._over_time): the
        // Python step then times its own attempt and hands over to the next backend if late
        if (microseconds_since(started) > config.time_limit_us) return false;
        optimised = checked(config, jac, twist, std::move(*lane), work, false);
        optimised.solve_us = pinv_us + microseconds_since(started);
    }
    out = weight < 1.0 ? blend(config, jac, twist, std::move(optimised), plain, weight) : std::move(optimised);
    out.sigma_min = work.pinv.sigma_min;
    return true;
}

}  // namespace native

namespace {

using namespace native;

// A part's report as the tuple solvers/command_step.py reads: (lane, stage, slack, signs,
// objective, active, held, beyond, scale, scaled, non_finite, overflow); lane None, "interval" or
// "closed_form".
py::object part_report(bool made, const PartReport& report) {
    if (!made) return py::none();
    py::object lane = report.lane ? py::object(py::str(report.interval ? "interval" : "closed_form")) : py::none();
    py::list signs(report.signs.size());  // +-1 as Python ints, as the lanes' details give them
    for (size_t i = 0; i < report.signs.size(); ++i) signs[i] = report.signs[i] > 0.0 ? 1 : -1;
    return py::make_tuple(lane, report.stage == LineStage::hard ? "hard" : "slack", float_list(report.slack), signs,
                          report.objective, indices_tuple(report.active), indices_tuple(report.held),
                          indices_tuple(report.beyond), report.scale, indices_tuple(report.scaled),
                          report.non_finite, report.overflow);
}

// _native.command_step: None (not covered) or (dq, status code, residual, min_abs_dq, below,
// limited, limit_scale, solve_us, sigma_min, optimised report or None, plain report or None).
py::object command_step_py(const py::tuple& config, const InArray& jacobian_in, const InArray& twist_in,
                           const InArray& q_in, const InArray& limits_in, const InArray& dq_now_in, double weight) {
    const StepConfig parsed = step_config(config);
    const auto jac = matrix_arg(jacobian_in, "jacobian");
    const auto n = jac.cols();
    const auto limits = matrix_arg(limits_in, "limits");
    if (limits.rows() != 3 || limits.cols() != n) throw py::value_error("limits must be (3, n)");
    StepWork work;
    StepAnswer answer;
    if (!command_step(parsed, jac, vector_arg(twist_in, "twist", jac.rows()), vector_arg(q_in, "q", n), limits,
                      vector_arg(dq_now_in, "dq_now", n), weight, work, answer)) {
        return py::none();
    }
    auto dq = new_vector(n);
    vector_view(dq) = answer.dq;
    return py::make_tuple(dq, static_cast<int>(answer.status), answer.residual, answer.min_abs,
                          indices_tuple(answer.below), indices_tuple(answer.limited), answer.limit_scale,
                          answer.solve_us, answer.sigma_min, part_report(answer.has_optimised, answer.optimised),
                          part_report(answer.has_plain, answer.plain));
}

}  // namespace

void register_command_step(pybind11::module_& m) {
    m.def("command_step", &command_step_py, py::arg("config"), py::arg("jacobian"), py::arg("twist"), py::arg("q"),
          py::arg("limits"), py::arg("dq_now"), py::arg("weight"),
          "One compiled CommandStepper step (solvers/native/command_step.hpp); None where the Python stepper "
          "answers.");
}
