// One control step of solvers.stepping.CommandStepper, compiled, for the resolvers whose every
// equation has a compiled kernel: pinv, and the qp's null-space lanes on a one-dimensional kernel
// (the ``interval`` and ``keep`` sign policies, no task relaxation).
//
// The step is the Python stepper's sequence, kernel for kernel: the joint limits' velocity box
// over h (limits.velocity_bounds), J^+ x_dot and ker J by the QR route (linalg.minimum_norm_solution),
// the qp's lanes (qp/lanes.py: IntervalLane, then ClosedFormLane), resolve()'s diagnostics and
// safety layer (resolvers/base.py) and the window blend (stepping.blend). Where the Python
// stepper would leave those lanes (a damped or ill-conditioned J*, a kernel that is not
// one-dimensional, no lane answer, a state outside the position limits) the step says it is
// not covered and the Python stepper answers it: the general path has one home, in Python. The
// Python stepper is this step's reference (tests/solvers/test_command_step.py).

#pragma once

#include "kernels.hpp"

namespace native {

enum class StepStatus : int { ok = 0, degraded = 1, failed = 2 };  // resolvers.task.Status, in order

// The resolvers the compiled step answers for (solvers/command_step.py's STEP_POLICIES maps them).
enum class StepPolicy : int { pinv = 0, interval = 1, keep = 2 };

struct StepConfig {
    StepPolicy policy;
    LineParameters line;        // qp/line.py line_parameters: v_s, floor, weights, tolerances
    double max_acceleration;    // rad/s^2; inf: no slew bound
    double floor_tolerance;     // resolvers.base.FLOOR_TOLERANCE
    double residual_tolerance;  // qp.verify.RESIDUAL_TOLERANCE
    double singular_threshold;  // linalg.SINGULAR_THRESHOLD
    double period;              // h, s
    double rate;                // position gain / h, 1/s
    double time_limit_us;       // the qp's time_limit_s, us; inf: none
};

// From the Python tuple (policy, line parameters 7-tuple, max_acceleration, floor_tolerance,
// residual_tolerance, singular_threshold, period, rate, time limit in us) that
// solvers/command_step.py builds.
StepConfig step_config(const py::tuple& values);

// What one resolve() of the step did, for the notes and details the Python side writes
// (solvers/command_step.py): the lane that answered and what resolve()'s checks changed.
struct PartReport {
    bool lane = false;      // a qp lane answered (else J^+ x_dot: pinv, or the plain part of a blend)
    bool interval = false;  // that lane: the interval lane (else the closed form)
    LineStage stage = LineStage::hard;
    std::vector<double> slack;
    std::vector<double> signs;  // +-1
    double objective = 0.0;
    Indices active;  // joints whose floor took slack (the lane's note)
    Indices held;    // joints the box holds at a bound
    Indices beyond;  // joints whose floor side lies beyond the box
    double scale = 1.0;  // the safety layer's factor (1: none)
    Indices scaled;      // the joints it scaled for
    bool non_finite = false, overflow = false;  // withheld: a non-finite answer, an overflowing residual
};

// The command of one step, with what the simulator records of it and what the stepper reports.
struct StepAnswer {
    Vector dq;
    StepStatus status = StepStatus::ok;
    double residual = 0.0, min_abs = 0.0;
    Indices below, limited;
    double limit_scale = 1.0;
    double solve_us = 0.0;  // the resolver calls' time (J^+ x_dot included, the box not), us
    double sigma_min = 0.0;
    bool has_optimised = false, has_plain = false;  // which resolve() calls the step made
    PartReport optimised, plain;
};

// Buffers one sequence of steps reuses.
struct StepWork {
    Vector lower, upper;
    MinimumNorm pinv;
};

// The step at J (task rows, n), x_dot, joint angles q (rad), theta_dot_now (rad/s) and window
// weight w; ``limits`` the (3, n) rows q_min, q_max, v_max. False: not covered (``out`` unset).
bool command_step(const StepConfig& config, const ConstMatrixMap& jac, const ConstVectorMap& twist,
                  const ConstVectorMap& q, const ConstMatrixMap& limits, const ConstVectorMap& dq_now, double weight,
                  StepWork& work, StepAnswer& out);

}  // namespace native
