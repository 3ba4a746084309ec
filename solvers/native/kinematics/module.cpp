// solvers._kinematics: the free-floating arm's per-step kinematics against Pinocchio's C++ API.
//
// Why this exists: a simulation step needs the end-effector pose, J* and J_bm (eqs. 2-4), the
// CLIK twist and the plant's Lie-group integration; through Pinocchio's Python bindings and numpy
// that is a dozen calls whose fixed costs (argument conversion, result arrays, dispatch) dwarf
// the arithmetic of a 7-joint arm. Here each of the three is one call. Pinocchio's own algorithms
// do the work (pinocchio.hpp: the instances compiled into libpinocchio_default.so), and eq. 4 is the
// kernel solvers._native uses too (../floating_base.hpp), so the answers are those of the Python
// references, which stay as the tests' references (tests/solvers/test_kinematics_twins.py):
//
//   FloatingModel               the model, from pin.Model.saveToString(), once per robot
//     .workspace()              a Workspace: pinocchio::Data and scratch, one per thread
//     .integrate                q (+) v h, the free-flyer's Lie group   pinocchio.integrate
//   Workspace.kinematics        pose, J*, J_m, J_bm, M    solvers.model.reference_kinematics
//     .step_kinematics          pose, J*, J_bm            (parts of the same reference)
//     .generalized_jacobian     J*
//     .base_jacobian            J_bm (crba only)
//   commanded_twist             CLIK: K [p_d - p; log3(R_d R^T)] + x_dot_d
//                                                         solvers.simulation.trajectory.commanded_twist
//
// A FloatingModel is immutable once built; a Workspace is not thread-safe (the Python side keeps
// one per thread, as it keeps one pinocchio.Data per thread). This module links against
// libpinocchio_default.so and libboost_serialization.so and finds them already loaded by
// `import pinocchio` (solvers/model.py imports pinocchio first; the loader matches them by soname).

#include "../floating_base.hpp"
#include "pinocchio.hpp"

#include <memory>
#include <string>

namespace {

using namespace native;
using kinematics::load_model;

using Matrix6x = Eigen::Matrix<double, 6, Eigen::Dynamic>;
using RowMatrix3 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
using ConstRotationMap = Eigen::Map<const RowMatrix3>;

class FloatingModel {
public:
    FloatingModel(const std::string& serialized, pinocchio::FrameIndex end_effector)
        : model(load_model(serialized)), end_effector(end_effector) {
        if (model.njoints < 2 || model.joints[1].shortname() != "JointModelFreeFlyer" || model.idx_qs[1] != 0 ||
            model.idx_vs[1] != 0) {
            throw py::value_error("the model's first joint must be a free-flyer (the floating base)");
        }
        if (model.nv <= 6) throw py::value_error("the model needs at least one joint besides the free-flyer");
        if (end_effector >= model.frames.size()) {
            throw py::value_error("end_effector is not a frame of the model (" + std::to_string(model.frames.size()) +
                                  " frames)");
        }
    }

    // q (+) v h: the Lie-group integration of the configuration (pin.integrate(model, q, v h)).
    py::array_t<double> integrate(const InArray& q_in, const InArray& velocity_in, double period) const {
        const Eigen::VectorXd q = vector_arg(q_in, "q_full", model.nq);
        const Eigen::VectorXd step = vector_arg(velocity_in, "velocity", model.nv) * period;
        Eigen::VectorXd result(model.nq);
        pinocchio::integrate(model, q, step, result);
        auto out = new_vector(model.nq);
        vector_view(out) = result;
        return out;
    }

    const pinocchio::Model model;
    const pinocchio::FrameIndex end_effector;
};

class Workspace {
public:
    explicit Workspace(std::shared_ptr<const FloatingModel> owner)
        : owner_(std::move(owner)), model_(owner_->model), data_(model_), nv_(model_.nv), dof_(model_.nv - 6),
          q_(model_.nq), frame_jacobian_(Matrix6x::Zero(6, nv_)), jacobian_rows_(6, nv_), coupling_(6, dof_) {}

    // (ee position (3,), ee rotation (3, 3), J* (6, n), J_bm (6, n)).
    py::tuple step_kinematics(const InArray& q_full) {
        update(q_full, true);
        auto generalized = new_matrix(6, dof_);
        generalized_jacobian_into(mass(), frame_jacobian(), matrix_view(generalized), coupling());
        return py::make_tuple(position(), rotation(), generalized, base_jacobian_array());
    }

    // (ee position, ee rotation, J*, J_m (6, n), J_bm, M (6+n, 6+n)).
    py::tuple kinematics(const InArray& q_full) {
        update(q_full, true);
        auto generalized = new_matrix(6, dof_);
        generalized_jacobian_into(mass(), frame_jacobian(), matrix_view(generalized), coupling());
        auto fixed_base = new_matrix(6, dof_);
        matrix_view(fixed_base) = jacobian_rows_.rightCols(dof_);
        auto mass_out = new_matrix(nv_, nv_);
        matrix_view(mass_out) = mass();
        return py::make_tuple(position(), rotation(), generalized, fixed_base, base_jacobian_array(), mass_out);
    }

    py::array_t<double> generalized_jacobian(const InArray& q_full) {
        update(q_full, true);
        auto generalized = new_matrix(6, dof_);
        generalized_jacobian_into(mass(), frame_jacobian(), matrix_view(generalized), coupling());
        return generalized;
    }

    // J_bm needs the base rows of M only: no frame Jacobian.
    py::array_t<double> base_jacobian(const InArray& q_full) {
        update(q_full, false);
        base_coupling_into(mass(), coupling());
        return base_jacobian_array();
    }

private:
    // crba (M, symmetrised as Python's pin.crba returns it) and, with `frame`, the frame Jacobian
    // in LOCAL_WORLD_ALIGNED, which also places the end-effector frame (data.oMf).
    void update(const InArray& q_full, bool frame) {
        q_ = vector_arg(q_full, "q_full", model_.nq);
        pinocchio::crba(model_, data_, Eigen::Ref<const Eigen::VectorXd>(q_));
        data_.M.triangularView<Eigen::StrictlyLower>() = data_.M.transpose().triangularView<Eigen::StrictlyLower>();
        if (frame) {
            pinocchio::computeFrameJacobian(model_, data_, q_, owner_->end_effector, pinocchio::LOCAL_WORLD_ALIGNED,
                                            frame_jacobian_);
            jacobian_rows_ = frame_jacobian_;  // row-major, as the kernel reads numpy's arrays
        }
    }

    // M is symmetric, so its column-major storage read row by row is M itself.
    ConstMatrixMap mass() const { return ConstMatrixMap(data_.M.data(), nv_, nv_); }
    ConstMatrixMap frame_jacobian() const { return ConstMatrixMap(jacobian_rows_.data(), 6, nv_); }
    MatrixMap coupling() { return MatrixMap(coupling_.data(), 6, dof_); }

    py::array_t<double> base_jacobian_array() const {
        auto out = new_matrix(6, dof_);
        matrix_view(out) = -coupling_;
        return out;
    }

    py::array_t<double> position() const {
        auto out = new_vector(3);
        vector_view(out) = data_.oMf[owner_->end_effector].translation();
        return out;
    }

    py::array_t<double> rotation() const {
        auto out = new_matrix(3, 3);
        matrix_view(out) = data_.oMf[owner_->end_effector].rotation();
        return out;
    }

    std::shared_ptr<const FloatingModel> owner_;
    const pinocchio::Model& model_;
    pinocchio::Data data_;
    const Eigen::Index nv_, dof_;
    Eigen::VectorXd q_;
    Matrix6x frame_jacobian_;  // columns outside the end effector's support stay zero
    RowMatrix jacobian_rows_;
    RowMatrix coupling_;
};

// x_dot_cmd = K [p_d - p; log3(R_d R^T)] + x_dot_d, a fresh array.
py::array_t<double> commanded_twist(const InArray& desired_position, const InArray& desired_rotation,
                                    const InArray& feed_forward, const InArray& position, const InArray& rotation,
                                    double gain) {
    const auto rotation_arg = [](const InArray& array, const char* name) {
        if (array.ndim() != 2 || array.shape(0) != 3 || array.shape(1) != 3) {
            throw py::value_error(std::string(name) + " must be a 3 x 3 rotation matrix");
        }
        return ConstRotationMap(array.data());
    };
    const Eigen::Matrix3d error = rotation_arg(desired_rotation, "desired_rotation") *
                                  rotation_arg(rotation, "rotation").transpose();
    auto out = new_vector(6);
    auto twist = vector_view(out);
    twist.head<3>() = vector_arg(desired_position, "desired_position", 3) - vector_arg(position, "position", 3);
    twist.tail<3>() = pinocchio::log3(error);
    twist *= gain;
    twist += vector_arg(feed_forward, "feed_forward", 6);
    return out;
}

}  // namespace

PYBIND11_MODULE(_kinematics, m) {
    m.doc() = "The free-floating arm's per-step kinematics on Pinocchio's C++ API (solvers/native/kinematics/module.cpp).";
    m.attr("PINOCCHIO_VERSION") = PINOCCHIO_VERSION;
    static py::object linalg_error = py::module_::import("numpy.linalg").attr("LinAlgError");
    py::register_local_exception_translator([](std::exception_ptr pointer) {
        try {
            if (pointer) std::rethrow_exception(pointer);
        } catch (const LinAlgError& error) {
            PyErr_SetString(linalg_error.ptr(), error.what());
        }
    });

    py::class_<FloatingModel, std::shared_ptr<FloatingModel>>(m, "FloatingModel")
        .def(py::init<const std::string&, pinocchio::FrameIndex>(), py::arg("serialized"), py::arg("end_effector"))
        .def_property_readonly("nq", [](const FloatingModel& self) { return self.model.nq; })
        .def_property_readonly("nv", [](const FloatingModel& self) { return self.model.nv; })
        .def("workspace", [](const std::shared_ptr<FloatingModel>& self) { return std::make_unique<Workspace>(self); })
        .def("integrate", &FloatingModel::integrate, py::arg("q_full"), py::arg("velocity"), py::arg("period"));

    py::class_<Workspace>(m, "Workspace")
        .def("step_kinematics", &Workspace::step_kinematics, py::arg("q_full"))
        .def("kinematics", &Workspace::kinematics, py::arg("q_full"))
        .def("generalized_jacobian", &Workspace::generalized_jacobian, py::arg("q_full"))
        .def("base_jacobian", &Workspace::base_jacobian, py::arg("q_full"));

    m.def("commanded_twist", &commanded_twist, py::arg("desired_position"), py::arg("desired_rotation"),
          py::arg("feed_forward"), py::arg("position"), py::arg("rotation"), py::arg("gain"));
}
