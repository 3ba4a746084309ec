// solvers._native.JointServo: the physics steps of the servo plant (solvers/simulation/plants/servo.py).
//
// Why compiled: the plant takes thousands of physics steps per simulated second (25 us by
// default), each a handful of 7-vector operations; in Python that is ~70-110 us per step, here
// well under a microsecond. Pinocchio stays in Python: the caller refreshes the floating-base mass
// matrix M and bias c (crba, nonLinearEffects) every few physics steps and passes them to
// `advance`, which freezes them over its steps.
//
// The maths (docstring of solvers/simulation/plants/servo.py has the full statement; the numpy
// reference twin, same name, is solvers/simulation/plants/joint_servo.py, tested against this one):
//
//   base elimination (zero momentum, unactuated base):
//       X = M_bb^{-1} M_bm,  H* = M_mm - M_mb X,  c* = c_m - M_mb M_bb^{-1} c_b,  J_bm = -X
//   joint dynamics:  H* theta_ddot + c* = tau - T_f
//   servo (decoupled PI on H*, conditional-integration anti-windup, saturated):
//       u = H* (K (e + xi / T_i) + theta_ddot_cmd) + c* [+ T_ss(theta_dot_cmd)],  e = theta_dot_cmd - theta_dot
//       tau = clamp(u, -tau_max, tau_max);  xi += dt e  unless joint i is saturated and e_i pushes further
//   LuGre (eq. 6) with the rate linearly implicit in the friction torque:
//       (H* + dt D) theta_dot+ = H* theta_dot + dt (tau - c* - T_f(z, theta_dot) + D theta_dot),
//       D = diag(sigma1 + sigma2 + sigma0 dt) (the friction's slope in theta_dot while sticking),
//       theta+ = theta + dt theta_dot+ (semi-implicit Euler),
//       z+ = z_ss + (z - z_ss) exp(-|theta_dot+| dt / g(theta_dot+))  (the exact update, rate held).

#include <pybind11/pybind11.h>
#include <pybind11/eigen.h>

#include <Eigen/Dense>

#include <cmath>
#include <stdexcept>
#include <string>

namespace py = pybind11;

namespace {

using Vector = Eigen::VectorXd;
using Matrix = Eigen::MatrixXd;

class JointServo {
public:
    JointServo(int joints, double bandwidth, double integral_time, const Vector& torque_limit, bool friction,
               const Vector& sigma0, const Vector& sigma1, const Vector& sigma2, const Vector& coulomb,
               const Vector& stiction, double stribeck_velocity, bool friction_feedforward, bool model_feedforward)
        : n_(joints), gain_(bandwidth), integral_time_(integral_time), limit_(torque_limit), friction_(friction),
          sigma0_(sigma0), sigma1_(sigma1), sigma2_(sigma2), coulomb_(coulomb), stiction_(stiction),
          stribeck_velocity_(stribeck_velocity), friction_feedforward_(friction_feedforward),
          model_feedforward_(model_feedforward), dq(Vector::Zero(joints)), z(Vector::Zero(joints)),
          xi(Vector::Zero(joints)), tau(Vector::Zero(joints)), friction_torque(Vector::Zero(joints)),
          ddq(Vector::Zero(joints)), motor_work(0.0), friction_work(0.0) {
        if (joints < 1) throw py::value_error("joints must be >= 1");
        for (const Vector* v : {&limit_, &sigma0_, &sigma1_, &sigma2_, &coulomb_, &stiction_}) {
            if (v->size() != joints) throw py::value_error("per-joint parameters must have one entry per joint");
        }
        if (!(integral_time > 0.0)) throw py::value_error("integral_time must be > 0");
        if (!(stribeck_velocity > 0.0)) throw py::value_error("stribeck_velocity must be > 0");
    }

    // g(theta_dot) of eq. 6, rad.
    double bristle_limit(int i, double rate) const {
        const double ratio = rate / stribeck_velocity_;
        return (coulomb_[i] + (stiction_[i] - coulomb_[i]) * std::exp(-ratio * ratio)) / sigma0_[i];
    }

    // T_f = sigma0 z + sigma1 dz/dt + sigma2 theta_dot (eq. 6), N m.
    double lugre_torque(int i, double bristle, double rate) const {
        const double derivative = rate - std::abs(rate) * bristle / bristle_limit(i, rate);
        return sigma0_[i] * bristle + sigma1_[i] * derivative + sigma2_[i] * rate;
    }

    // Stribeck curve T_ss(theta_dot) (eq. 6 at dz/dt = 0), N m.
    double steady_friction(int i, double rate) const {
        const double sign = (rate > 0.0) - (rate < 0.0);
        return sign * sigma0_[i] * bristle_limit(i, rate) + sigma2_[i] * rate;
    }

    // The physics steps of `advance` with H*, c* frozen; state copied in and out of stack-sized
    // vectors (Max rows at most) around the loop.
    template <int Max>
    Vector run_steps(const Matrix& inertia_in, const Vector& coriolis_in, const Eigen::Ref<const Vector>& cmd0_in,
                     const Eigen::Ref<const Vector>& cmd_rate_in, int steps, double dt) {
        using M = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, Max, Max>;
        using V = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, Max, 1>;
        const M inertia = inertia_in;
        const V coriolis = coriolis_in, cmd0 = cmd0_in, cmd_rate = cmd_rate_in;
        V dq = this->dq, z = this->z, xi = this->xi, tau = this->tau, ddq = this->ddq;  // kept by steps = 0
        V friction_torque = V::Zero(n_);  // stays zero without friction
        V slope = V::Zero(n_);
        if (friction_) slope = sigma1_ + sigma2_ + dt * sigma0_;
        M implicit = inertia;
        implicit.diagonal() += dt * slope;
        Eigen::LLT<M> solver(implicit);
        if (solver.info() != Eigen::Success) throw std::runtime_error("joint inertia is not positive definite");

        V displacement = V::Zero(n_), error(n_), command(n_), demand(n_), servo(n_), rhs(n_), next(n_);
        // g(theta_dot) at the current rate: computed once per step, after the bristle update, and
        // reused by the next step's friction torque (same rate).
        V g(n_);
        for (int i = 0; i < n_; ++i) g[i] = friction_ ? bristle_limit(i, dq[i]) : 1.0;
        for (int step = 0; step < steps; ++step) {
            command = cmd0 + (step * dt) * cmd_rate;
            error = command - dq;
            if (friction_) {
                for (int i = 0; i < n_; ++i) {
                    const double derivative = dq[i] - std::abs(dq[i]) * z[i] / g[i];
                    friction_torque[i] = sigma0_[i] * z[i] + sigma1_[i] * derivative + sigma2_[i] * dq[i];
                }
            }
            demand = gain_ * (error + xi / integral_time_);
            if (model_feedforward_) demand += cmd_rate;
            servo.noalias() = inertia * demand;
            if (model_feedforward_) servo += coriolis;
            for (int i = 0; i < n_; ++i) {
                if (friction_feedforward_ && friction_) servo[i] += steady_friction(i, command[i]);
                const bool saturated = std::abs(servo[i]) > limit_[i];
                tau[i] = saturated ? std::copysign(limit_[i], servo[i]) : servo[i];
                // Conditional integration: stop integrating an error that drives further into the limit.
                if (!(saturated && error[i] * servo[i] > 0.0)) xi[i] += dt * error[i];
            }
            rhs.noalias() = inertia * dq;
            rhs += dt * (tau - coriolis - friction_torque + slope.cwiseProduct(dq));
            next = solver.solve(rhs);
            ddq = (next - dq) / dt;
            motor_work += dt * tau.dot(next);
            friction_work += dt * (friction_torque + slope.cwiseProduct(next - dq)).dot(next);
            dq = next;
            displacement += dt * dq;
            if (friction_) {
                for (int i = 0; i < n_; ++i) {
                    g[i] = bristle_limit(i, dq[i]);
                    const double decay = std::exp(-std::abs(dq[i]) * dt / g[i]);
                    const double sign = (dq[i] > 0.0) - (dq[i] < 0.0);
                    z[i] = decay * z[i] + sign * g[i] * (1.0 - decay);
                }
            }
        }
        this->dq = dq;
        this->z = z;
        this->xi = xi;
        this->tau = tau;
        this->ddq = ddq;
        return Vector(displacement);
    }

    // `steps` physics steps of length dt with M (b+n square) and c (b+n) frozen; the command is
    // cmd0 + cmd_rate * s at s seconds into the call. Returns the generalized displacement
    // [J_bm delta_theta; delta_theta] (b+n) to integrate the configuration with, and the base twist
    // J_bm theta_dot at the end (b).
    py::tuple advance(const Eigen::Ref<const Matrix>& mass, const Eigen::Ref<const Vector>& bias,
                      const Eigen::Ref<const Vector>& cmd0, const Eigen::Ref<const Vector>& cmd_rate, int steps,
                      double dt) {
        const Eigen::Index size = mass.rows();
        const Eigen::Index b = size - n_;
        if (mass.cols() != size || b < 0 || bias.size() != size) {
            throw py::value_error("mass must be (b+n, b+n) and bias (b+n,) with n = " + std::to_string(n_));
        }
        if (cmd0.size() != n_ || cmd_rate.size() != n_) throw py::value_error("commands must have n entries");
        if (steps < 0 || !(dt > 0.0)) throw py::value_error("steps must be >= 0 and dt > 0");
        Matrix inertia = mass.bottomRightCorner(n_, n_);
        Vector coriolis = bias.tail(n_);
        Matrix base_jacobian(b, n_);
        if (b > 0) {
            Eigen::LLT<Matrix> base(mass.topLeftCorner(b, b));
            if (base.info() != Eigen::Success) throw std::runtime_error("base inertia is not positive definite");
            const Matrix coupling = base.solve(mass.topRightCorner(b, n_));  // X = M_bb^{-1} M_bm
            inertia.noalias() -= mass.bottomLeftCorner(n_, b) * coupling;
            coriolis.noalias() -= coupling.transpose() * bias.head(b);  // M_mb M_bb^{-1} c_b, M symmetric
            base_jacobian = -coupling;
        }
        inertia = 0.5 * (inertia + inertia.transpose()).eval();
        // Small arms run with stack-sized matrices (no heap, bounded loops); any size works.
        Vector displacement;
        if (n_ <= 8) {
            displacement = run_steps<8>(inertia, coriolis, cmd0, cmd_rate, steps, dt);
        } else if (n_ <= 16) {
            displacement = run_steps<16>(inertia, coriolis, cmd0, cmd_rate, steps, dt);
        } else {
            displacement = run_steps<Eigen::Dynamic>(inertia, coriolis, cmd0, cmd_rate, steps, dt);
        }
        for (int i = 0; i < n_; ++i) friction_torque[i] = friction_ ? lugre_torque(i, z[i], dq[i]) : 0.0;
        Vector generalized(size);
        generalized.head(b) = base_jacobian * displacement;
        generalized.tail(n_) = displacement;
        return py::make_tuple(generalized, Vector(base_jacobian * dq));
    }

    // State setters from Python (e.g. the paper mode's redrawn bristles): sizes checked.
    void set(Vector& target, const Vector& value, const char* name) {
        if (value.size() != n_) throw py::value_error(std::string(name) + " must have one entry per joint");
        target = value;
    }

private:
    int n_;
    double gain_, integral_time_;
    Vector limit_;
    bool friction_;
    Vector sigma0_, sigma1_, sigma2_, coulomb_, stiction_;
    double stribeck_velocity_;
    bool friction_feedforward_, model_feedforward_;

public:
    Vector dq, z, xi, tau, friction_torque, ddq;
    double motor_work, friction_work;
};

}  // namespace

void register_servo(py::module_& module) {
    py::class_<JointServo>(module, "JointServo",
                           "Servoed joints with LuGre friction on the base-eliminated arm dynamics (servo.cpp).")
        .def(py::init<int, double, double, const Vector&, bool, const Vector&, const Vector&, const Vector&,
                      const Vector&, const Vector&, double, bool, bool>(),
             py::arg("joints"), py::arg("bandwidth"), py::arg("integral_time"), py::arg("torque_limit"),
             py::arg("friction"), py::arg("sigma0"), py::arg("sigma1"), py::arg("sigma2"), py::arg("coulomb"),
             py::arg("stiction"), py::arg("stribeck_velocity"), py::arg("friction_feedforward"),
             py::arg("model_feedforward"))
        .def("advance", &JointServo::advance, py::arg("mass"), py::arg("bias"), py::arg("cmd0"), py::arg("cmd_rate"),
             py::arg("steps"), py::arg("dt"))
        .def("torque", &JointServo::lugre_torque, py::arg("joint"), py::arg("z"), py::arg("rate"))
        .def("bristle_limit", &JointServo::bristle_limit, py::arg("joint"), py::arg("rate"))
        .def_property("dq", [](const JointServo& s) { return Vector(s.dq); },
                      [](JointServo& s, const Vector& v) { s.set(s.dq, v, "dq"); })
        .def_property("z", [](const JointServo& s) { return Vector(s.z); },
                      [](JointServo& s, const Vector& v) { s.set(s.z, v, "z"); })
        .def_property("xi", [](const JointServo& s) { return Vector(s.xi); },
                      [](JointServo& s, const Vector& v) { s.set(s.xi, v, "xi"); })
        .def_property_readonly("tau", [](const JointServo& s) { return Vector(s.tau); })
        .def_property_readonly("friction", [](const JointServo& s) { return Vector(s.friction_torque); })
        .def_property_readonly("ddq", [](const JointServo& s) { return Vector(s.ddq); })
        .def_readwrite("motor_work", &JointServo::motor_work)
        .def_readwrite("friction_work", &JointServo::friction_work);
}
