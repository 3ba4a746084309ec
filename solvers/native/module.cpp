// solvers._native: the per-step arithmetic of a resolve, compiled.
//
// Why this exists: the matrices are tiny (J* is 6 x 7), so a resolve step written with numpy
// makes a dozen library calls whose fixed cost per call is larger than the arithmetic inside
// them. Each function here replaces one group of such calls with one call; the maths is that of
// the Python module named beside it, whose docstrings cite the paper's equations. One source file
// per concept, mirroring the Python modules:
//
//   model.cpp        generalized_jacobian   eq. 4: J* = J_m - J_b H_b^{-1} H_bm   (solvers/model.py)
//                    momentum_velocity      eq. 3: [J_bm theta_dot; theta_dot]
//   linalg.cpp       minimum_norm, pseudoinverse, damping_for
//                                           J^+ x_dot, ker J, singular values     (solvers/linalg.py)
//   gpm.cpp          gpm_step, GpmFactor    eqs. 8-11, any kernel dimension       (solvers/resolvers/gpm.py)
//   qp_line.cpp      solve_line, line_answer, qp_lane, keep_signs, LineStage, choose_interval
//                                           the slack QP on a 1-D kernel          (solvers/resolvers/qp/line.py)
//   diagnostics.cpp  diagnose               resolve()'s common diagnostics        (solvers/resolvers/base.py)
//   limits.cpp       velocity_box, scale_factor, at_bounds
//                                           the joint limits' box, safety layer   (solvers/limits.py)
//   preview.cpp      plan_null_path         the qp's preview plan                 (solvers/resolvers/qp/preview.py)
//   command_step.cpp command_step           one CommandStepper step of pinv or the qp's lanes
//                                                                                 (solvers/stepping.py)
//
// A function with a Python reference (gpm_step, damping_for, keep_signs, choose_interval, plan_null_path,
// momentum_velocity and limits.cpp's)
// is its compiled twin:
// same name, same arguments, the same answers (tests/solvers/test_twins.py). Enums are exposed
// here with the member names the Python side uses, so no integer code is copied by hand.
//
// The free-floating arm's kinematics run on Pinocchio's C++ API in a second module,
// solvers._kinematics (solvers/native/kinematics/): this one knows no Pinocchio.
//
// Linear algebra is Eigen's (LLT, HouseholderQR, SelfAdjointEigenSolver, JacobiSVD); nothing
// numerical is hand-rolled beyond the closed forms of the paper's one-dimensional problems.
//
// To add a concept: a new file defining `void register_<concept>(pybind11::module_& m)`, its
// declaration and call below, and its path in setup.py.

#include "kernels.hpp"

void register_model(pybind11::module_& m);
void register_linalg(pybind11::module_& m);
void register_gpm(pybind11::module_& m);
void register_qp_line(pybind11::module_& m);
void register_diagnostics(pybind11::module_& m);
void register_servo(pybind11::module_& m);
void register_limits(pybind11::module_& m);
void register_preview(pybind11::module_& m);
void register_command_step(pybind11::module_& m);

PYBIND11_MODULE(_native, m) {
    m.doc() = "Compiled per-step arithmetic of stribeck's resolvers (solvers/native/module.cpp lists the files).";
    static pybind11::object linalg_error = pybind11::module_::import("numpy.linalg").attr("LinAlgError");
    pybind11::register_exception_translator([](std::exception_ptr pointer) {
        try {
            if (pointer) std::rethrow_exception(pointer);
        } catch (const native::LinAlgError& error) {
            PyErr_SetString(linalg_error.ptr(), error.what());
        }
    });
    register_model(m);
    register_linalg(m);
    register_gpm(m);
    register_qp_line(m);
    register_diagnostics(m);
    register_servo(m);
    register_limits(m);
    register_preview(m);
    register_command_step(m);
}
