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
// Python stepper is this step's reference (tests/solvers/simulation/test_compiled_loop.py).

#pragma once

#include "kernels.hpp"

namespace native {

enum class StepStatus : int { ok = 0, degraded = 1, failed = 2 };  // resolvers.task.Status, in order

// The resolvers the compiled step answers for (solvers/simulation/compiled.py maps them).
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
};

// From the Python tuple (policy, line parameters 7-tuple, max_acceleration, floor_tolerance,
// residual_tolerance, singular_threshold, period, rate) that solvers/simulation/compiled.py builds.
StepConfig step_config(const py::tuple& values);

// The command of one step, with what the simulator records of it.
struct StepAnswer {
    Vector dq;
    StepStatus status;
    double residual, min_abs;
    Indices below, limited;
    double limit_scale;
    double solve_us;  // the resolver calls' time (the box and J^+ x_dot included), us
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
