// The compiled kernels one command step is made of, callable from C++ without Python objects.
//
// Each is defined in the concept file named beside it, whose pybind11 wrapper (the _native
// function of the same name without `_core`) converts arguments and results and calls it. They
// are declared here so that command_step.cpp (one control step) and solvers._kinematics' loop can
// call them with the GIL released: no function here touches a Python object.

#pragma once

#include "arrays.hpp"

#include <optional>
#include <vector>

namespace native {

using Indices = std::vector<long>;

// -- qp_line.cpp: the slack QP on a one-dimensional kernel (solvers/resolvers/qp/line.py) ----

// What the closed forms read of the call's constraints (solvers/resolvers/qp/constraints.py) and
// of its parameters; the box and the slew arrive as the window of z they leave.
struct LineParameters {
    double stribeck_velocity;
    double floor;  // v_s (1 + margin), rad/s
    double slack_linear_weight;
    double slack_quadratic_weight;
    double continuity_weight;
    double zero_fraction;  // signs.ZERO_FRACTION
    double still_joint;    // band.STILL_JOINT
};

// The stages of solvers.resolvers.qp.problem.Stage that have a closed form here; exposed to Python
// as _native.LineStage with the same member names as Stage's values.
enum class LineStage { hard, slack };

struct Window {
    double lo, hi;  // lo > hi: no z
};

struct LineSolution {
    LineStage stage;
    double z;  // NaN: the stage returned is infeasible
    std::vector<double> signs;
};

// The minimiser z along n of one stage (no stage: the first feasible of hard and slack), within
// ``window``; ``given_signs`` nullptr: chosen by the keep policy in the same pass.
LineSolution solve_line_core(const ConstVectorMap& normal, const ConstVectorMap& particular,
                             const ConstVectorMap& current, const double* given_signs, const LineParameters& p,
                             Window window, std::optional<LineStage> stage);

struct LineAnswer {
    bool ok;
    Vector dq;
    std::vector<double> slack;
    double objective;
};

// theta_dot = p + z n, checked (the tolerances of qp/verify.py; lower and upper nullptr: no box).
LineAnswer line_answer_core(const ConstMatrixMap& jac, const ConstVectorMap& twist, const ConstVectorMap& normal,
                            const ConstVectorMap& particular, const ConstVectorMap& current, const double* lower,
                            const double* upper, const std::vector<double>& signs, LineStage stage, double z,
                            const LineParameters& p, double floor_tolerance, double residual_tolerance);

// constraints.line_window: the z the box leaves (lower and upper nullptr: none), and within it the
// slew around ``current`` (reach inf: none).
Window line_window_core(const ConstVectorMap& normal, const ConstVectorMap& particular, const ConstVectorMap& current,
                        const double* lower, const double* upper, double reach);

struct IntervalChoice {
    double lo, hi;
    std::vector<double> signs;
    double z_now, z;
    bool inside;
    long count;
};

// intervals.choose_interval: the band-free interval chosen and z in it (none: no interval).
std::optional<IntervalChoice> choose_interval_core(const ConstVectorMap& normal, const ConstVectorMap& particular,
                                                   const ConstVectorMap& current, const ConstVectorMap& lower,
                                                   const ConstVectorMap& upper, double stribeck_velocity,
                                                   double floor, double continuity_weight, double reach);

// -- linalg.cpp: J^+ x_dot (solvers/linalg.py) ------------------------------------------------

struct MinimumNorm {
    RowMatrix kernel;  // ker J as rows (n - m, n)
    Vector sigma;      // descending (m,)
    double sigma_min;
    Vector particular;  // J^+ x_dot (n,)
};

// The QR route of minimum_norm (wide J, sigma_min >= threshold, kappa <= 1e4): false when it is
// not taken (the SVD route answers those).
bool minimum_norm_qr_core(const ConstMatrixMap& jac, const ConstVectorMap& twist, double threshold, MinimumNorm& out);

// -- limits.cpp: the joint limits' box and the safety layer (solvers/limits.py) ---------------

// The box at joint angles q into lower and upper; returns the joints outside their position
// limits. ``finite`` false (the box unfinished) for a non-finite q.
Indices velocity_box_core(const ConstVectorMap& q, const ConstMatrixMap& limits, double rate, VectorMap lower,
                          VectorMap upper, bool& finite);

struct ScaleFactor {
    double scale;
    Indices limited;
    bool clipped;
};

ScaleFactor scale_factor_core(const ConstVectorMap& dq, const ConstVectorMap& lower, const ConstVectorMap& upper,
                              double rounding);

// The joints within ``tolerance`` of a side of the box; ``outside``: some dq_i beyond it.
Indices at_bounds_core(const ConstVectorMap& dq, const ConstVectorMap& lower, const ConstVectorMap& upper,
                       double tolerance, bool& outside);

// -- diagnostics.cpp: resolve()'s common diagnostics (solvers/resolvers/base.py) --------------

struct Diagnosis {
    bool finite;
    double residual;  // ||J dq - x_dot||
    double min_abs;   // min_i |dq_i|
    Indices below;    // |dq_i| < floor
};

Diagnosis diagnose_core(const ConstMatrixMap& jac, const ConstVectorMap& twist, const ConstVectorMap& dq, double floor);

// Joint indices as the Python tuple, and floats as the Python list, the wrappers return (limits.cpp).
py::tuple indices_tuple(const Indices& indices);
py::list float_list(const std::vector<double>& values);

inline ConstVectorMap view(const Vector& vector) { return ConstVectorMap(vector.data(), vector.size()); }

}  // namespace native
