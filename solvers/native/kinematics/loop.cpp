// A run's control loop on the kinematic plant, compiled: solvers.simulation.runner's loop
// (measure, kinematics, CLIK twist, one CommandStepper command, record, integrate) for the steps
// the compiled command step covers (../command_step.hpp), with the GIL released.
//
// Per sample k, as the Python loop (its reference, tests/solvers/simulation/test_compiled_loop.py):
//   pose, J* and J_bm at q_k                          Workspace::step_into (eqs. 2-4)
//   x_dot_cmd = K [p_d - p; log3(R_d R^T)] + x_dot_d  commanded_twist_into
//   theta_dot_cmd from the previous command           native::command_step
//   v_k = [J_bm theta_dot; theta_dot]                 eq. 3 (the kinematic plant: momentum conservation)
//   q_k+1 = q_k (+) v_k h                             FloatingModel::integrate_into
// and the sample's record in the run's arrays. ``run`` stops at the first step the compiled step
// does not cover and returns its index: the Python stepper takes that step, then the loop goes on.

#include "workspace.hpp"
#include "../command_step.hpp"

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>

namespace kinematics {

namespace {

using BoolArray = py::array_t<bool, py::array::c_style>;
using CodeArray = py::array_t<std::int8_t, py::array::c_style>;
using OutArray = py::array_t<double, py::array::c_style>;

bool has_shape(const py::array& array, std::initializer_list<py::ssize_t> shape) {
    if (array.ndim() != static_cast<py::ssize_t>(shape.size())) return false;
    py::ssize_t axis = 0;
    for (py::ssize_t size : shape) {
        if (array.shape(axis++) != size) return false;
    }
    return true;
}

// A writable C-contiguous array of the dtype of ``Array`` (float64, int8 or bool) and of
// ``shape``, written in place (ValueError naming it otherwise).
template <typename Array>
Array checked_out(const py::object& value, const char* name, std::initializer_list<py::ssize_t> shape) {
    if (!py::isinstance<Array>(value)) {
        throw py::value_error(std::string(name) + " must be a C-contiguous array of the right dtype");
    }
    Array array = value.cast<Array>();
    if (!(array.flags() & py::array::c_style) || !array.writeable() || !has_shape(array, shape)) {
        throw py::value_error(std::string(name) + " must be writable and C-contiguous, of the run's shape");
    }
    return array;
}

// Not thread-safe, as a Workspace is not: one loop per run (solvers/simulation/runner.py makes
// one), its record arrays set once before run() and not changed while it runs.
class KinematicLoop {
public:
    // ``path_position`` (S, 3), ``path_rotation`` (S, 3, 3), ``feed_forward`` (S, 6): the path
    // sampled at the run's S samples (inertial frame); ``weights`` (S,) the window weights;
    // ``limits`` (3, n) q_min, q_max, v_max; ``config`` command_step's tuple; ``gain`` the CLIK gain.
    KinematicLoop(std::shared_ptr<FloatingModel> model, const py::tuple& config, const InArray& limits,
                  const InArray& path_position, const InArray& path_rotation, const InArray& feed_forward,
                  const InArray& weights, double gain)
        : model_(model), workspace_(model), config_(step_config(config)), limits_(limits),
          path_position_(path_position), path_rotation_(path_rotation), feed_forward_(feed_forward),
          weights_(weights), gain_(gain), samples_(weights.ndim() == 1 ? weights.shape(0) : 0),
          dof_(workspace_.dof()) {
        if (samples_ < 1) throw py::value_error("weights must be a vector of one weight per sample");
        if (model_->model.nq != 7 + dof_) {  // theta = q_full[7:]: one coordinate per joint
            throw py::value_error("the model must have one configuration coordinate per joint");
        }
        if (!has_shape(limits, {3, dof_})) throw py::value_error("limits must be (3, n)");
        if (!has_shape(path_position, {samples_, 3}) || !has_shape(path_rotation, {samples_, 3, 3}) ||
            !has_shape(feed_forward, {samples_, 6})) {
            throw py::value_error("the path must have one position, rotation and twist per sample");
        }
        if (!(config_.period > 0.0 && std::isfinite(config_.period))) {
            throw py::value_error("the control period must be positive and finite");
        }
    }

    // The run's record (runner._Recorder's arrays, S samples each), written by ``run``.
    void record_into(const py::object& q, const py::object& v, const py::object& ee_position,
                     const py::object& ee_rotation, const py::object& jacobian, const py::object& twist,
                     const py::object& dq_now, const py::object& dq_cmd, const py::object& residual,
                     const py::object& solve_us, const py::object& status, const py::object& limited,
                     const py::object& limit_scale) {
        const py::ssize_t s = samples_, n = dof_, nq = model_->model.nq, nv = model_->model.nv;
        record_ = Record{checked_out<OutArray>(q, "q", {s, nq}), checked_out<OutArray>(v, "v", {s, nv}),
                         checked_out<OutArray>(ee_position, "ee_position", {s, 3}),
                         checked_out<OutArray>(ee_rotation, "ee_rotation", {s, 3, 3}),
                         checked_out<OutArray>(jacobian, "jacobian", {s, 6, n}),
                         checked_out<OutArray>(twist, "twist", {s, 6}), checked_out<OutArray>(dq_now, "dq_now", {s, n}),
                         checked_out<OutArray>(dq_cmd, "dq_cmd", {s, n}),
                         checked_out<OutArray>(residual, "residual", {s}),
                         checked_out<OutArray>(solve_us, "solve_us", {s}),
                         checked_out<CodeArray>(status, "status", {s}), checked_out<BoolArray>(limited, "limited", {s, n}),
                         checked_out<OutArray>(limit_scale, "limit_scale", {s})};
        recording_ = true;
    }

    // Samples start..stop-1 from configuration q_full (at sample ``start``) and the previous
    // command: (the first sample not taken, q_full there, the last command). The first sample
    // not taken is ``stop``, or the first one the compiled step does not cover.
    py::tuple run(const InArray& q_full_in, const InArray& command_in, py::ssize_t start, py::ssize_t stop) {
        if (!recording_) throw py::value_error("record_into must be called before run");
        if (!(0 <= start && start <= stop && stop <= samples_)) throw py::value_error("need 0 <= start <= stop <= samples");
        Eigen::VectorXd q = vector_arg(q_full_in, "q_full", model_->model.nq);
        Eigen::VectorXd command = vector_arg(command_in, "command", dof_);
        const Pointers out = pointers();
        py::ssize_t k = start;
        {
            py::gil_scoped_release release;
            for (; k < stop; ++k) {
                if (!sample(k, q, command, out)) break;
            }
        }
        auto q_out = new_vector(q.size());
        vector_view(q_out) = q;
        auto command_out = new_vector(command.size());
        vector_view(command_out) = command;
        return py::make_tuple(k, q_out, command_out);
    }

private:
    struct Record {
        OutArray q, v, ee_position, ee_rotation, jacobian, twist, dq_now, dq_cmd, residual, solve_us;
        CodeArray status;
        BoolArray limited;
        OutArray limit_scale;
    };

    struct Pointers {
        double *q, *v, *ee_position, *ee_rotation, *jacobian, *twist, *dq_now, *dq_cmd, *residual, *solve_us;
        std::int8_t* status;
        bool* limited;
        double* limit_scale;
    };

    Pointers pointers() {
        Record& r = record_;
        return Pointers{r.q.mutable_data(), r.v.mutable_data(), r.ee_position.mutable_data(),
                        r.ee_rotation.mutable_data(), r.jacobian.mutable_data(), r.twist.mutable_data(),
                        r.dq_now.mutable_data(), r.dq_cmd.mutable_data(), r.residual.mutable_data(),
                        r.solve_us.mutable_data(), r.status.mutable_data(), r.limited.mutable_data(),
                        r.limit_scale.mutable_data()};
    }

    // Sample k (module comment); false where the step is not covered: q and the command are
    // unchanged, and the sample's rows written so far (pose, J*, twist) are the Python loop's to
    // overwrite.
    bool sample(py::ssize_t k, Eigen::VectorXd& q, Eigen::VectorXd& command, const Pointers& out) {
        const Eigen::Index n = dof_, nq = q.size(), nv = n + 6;
        MatrixMap jacobian(out.jacobian + k * 6 * n, 6, n);
        workspace_.step_into(ConstVectorMap(q.data(), nq), jacobian);
        // the pose as the Python loop reads it: row-major copies (the same products, in the same order)
        VectorMap position(out.ee_position + k * 3, 3);
        position = workspace_.position();
        Eigen::Map<RowMatrix3> rotation(out.ee_rotation + k * 9);
        rotation = workspace_.rotation();
        VectorMap twist(out.twist + k * 6, 6);
        commanded_twist_into(ConstVectorMap(path_position_.data() + k * 3, 3),
                             ConstRotationMap(path_rotation_.data() + k * 9),
                             ConstVectorMap(feed_forward_.data() + k * 6, 6), ConstVectorMap(position.data(), 3),
                             ConstRotationMap(rotation.data()), gain_, twist);
        const ConstMatrixMap jac(jacobian.data(), 6, n);
        const ConstMatrixMap limits(limits_.data(), 3, n);
        if (!command_step(config_, jac, ConstVectorMap(twist.data(), 6), ConstVectorMap(q.data() + 7, n), limits,
                          ConstVectorMap(command.data(), n), weights_.data()[k], work_, answer_)) {
            return false;
        }
        VectorMap(out.q + k * nq, nq) = q;
        VectorMap(out.dq_now + k * n, n) = command;
        VectorMap(out.dq_cmd + k * n, n) = answer_.dq;
        base_jacobian_ = -workspace_.coupling_matrix();
        VectorMap velocity(out.v + k * nv, nv);
        velocity.head<6>().noalias() = ConstMatrixMap(base_jacobian_.data(), 6, n) * answer_.dq;
        velocity.tail(n) = answer_.dq;
        out.residual[k] = answer_.residual;
        out.solve_us[k] = answer_.solve_us;
        out.status[k] = static_cast<std::int8_t>(answer_.status);
        if (!answer_.limited.empty()) {
            for (long joint : answer_.limited) out.limited[k * n + joint] = true;
            out.limit_scale[k] = answer_.limit_scale;
        }
        command = answer_.dq;
        if (k + 1 < samples_) {
            velocity_ = velocity;
            model_->integrate_into(q, velocity_, config_.period, next_);
            q = next_;
        }
        return true;
    }

    std::shared_ptr<const FloatingModel> model_;
    Workspace workspace_;
    const StepConfig config_;
    const InArray limits_, path_position_, path_rotation_, feed_forward_, weights_;
    const double gain_;
    const py::ssize_t samples_;
    const Eigen::Index dof_;
    Record record_;
    bool recording_ = false;
    StepWork work_;
    StepAnswer answer_;
    RowMatrix base_jacobian_;
    Eigen::VectorXd velocity_, next_;
};

}  // namespace

void register_loop(py::module_& m) {
    py::class_<KinematicLoop>(m, "KinematicLoop",
                              "A run's control loop on the kinematic plant (solvers/native/kinematics/loop.cpp).")
        .def(py::init<std::shared_ptr<FloatingModel>, const py::tuple&, const InArray&, const InArray&,
                      const InArray&, const InArray&, const InArray&, double>(),
             py::arg("model"), py::arg("config"), py::arg("limits"), py::arg("path_position"),
             py::arg("path_rotation"), py::arg("feed_forward"), py::arg("weights"), py::arg("gain"))
        .def("record_into", &KinematicLoop::record_into, py::arg("q"), py::arg("v"), py::arg("ee_position"),
             py::arg("ee_rotation"), py::arg("jacobian"), py::arg("twist"), py::arg("dq_now"), py::arg("dq_cmd"),
             py::arg("residual"), py::arg("solve_us"), py::arg("status"), py::arg("limited"), py::arg("limit_scale"))
        .def("run", &KinematicLoop::run, py::arg("q_full"), py::arg("command"), py::arg("start"), py::arg("stop"));
}

}  // namespace kinematics
