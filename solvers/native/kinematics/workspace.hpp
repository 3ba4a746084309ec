// The model and the per-thread workspace of solvers._kinematics (module.cpp binds them; loop.cpp
// steps a whole run on them). Every Python-facing method converts its arguments and calls the
// C++ one beside it, so a loop in C++ and a loop in Python run the same arithmetic.

#pragma once

#include "../floating_base.hpp"
#include "pinocchio.hpp"

#include <memory>
#include <string>

namespace kinematics {

using namespace native;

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
    // (VectorXd arguments: the types libpinocchio_default's instance of integrate is compiled for.)
    void integrate_into(const Eigen::VectorXd& q, const Eigen::VectorXd& velocity, double period,
                        Eigen::VectorXd& result) const {
        const Eigen::VectorXd step = velocity * period;
        result.resize(model.nq);
        pinocchio::integrate(model, q, step, result);
    }

    py::array_t<double> integrate(const InArray& q_in, const InArray& velocity_in, double period) const {
        Eigen::VectorXd result(model.nq);
        integrate_into(vector_arg(q_in, "q_full", model.nq), vector_arg(velocity_in, "velocity", model.nv), period,
                       result);  // (copies into VectorXd)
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

    // Pose, J* (into ``generalized``, 6 x n) and the coupling X = -J_bm at q_full (eqs. 2-4).
    void step_into(const ConstVectorMap& q_full, MatrixMap generalized) {
        update(q_full, true);
        generalized_jacobian_into(mass(), frame_jacobian(), generalized, coupling());
    }

    const Eigen::Vector3d& position() const { return data_.oMf[owner_->end_effector].translation(); }
    const Eigen::Matrix3d& rotation() const { return data_.oMf[owner_->end_effector].rotation(); }
    const RowMatrix& coupling_matrix() const { return coupling_; }
    Eigen::Index dof() const { return dof_; }

    // (ee position (3,), ee rotation (3, 3), J* (6, n), J_bm (6, n)).
    py::tuple step_kinematics(const InArray& q_full) {
        auto generalized = new_matrix(6, dof_);
        step_into(vector_arg(q_full, "q_full", model_.nq), matrix_view(generalized));
        return py::make_tuple(position_array(), rotation_array(), generalized, base_jacobian_array());
    }

    // (ee position, ee rotation, J*, J_m (6, n), J_bm, M (6+n, 6+n)).
    py::tuple kinematics(const InArray& q_full) {
        auto generalized = new_matrix(6, dof_);
        step_into(vector_arg(q_full, "q_full", model_.nq), matrix_view(generalized));
        auto fixed_base = new_matrix(6, dof_);
        matrix_view(fixed_base) = jacobian_rows_.rightCols(dof_);
        auto mass_out = new_matrix(nv_, nv_);
        matrix_view(mass_out) = mass();
        return py::make_tuple(position_array(), rotation_array(), generalized, fixed_base, base_jacobian_array(),
                              mass_out);
    }

    py::array_t<double> generalized_jacobian(const InArray& q_full) {
        auto generalized = new_matrix(6, dof_);
        step_into(vector_arg(q_full, "q_full", model_.nq), matrix_view(generalized));
        return generalized;
    }

    // J_bm needs the base rows of M only: no frame Jacobian.
    py::array_t<double> base_jacobian(const InArray& q_full) {
        update(vector_arg(q_full, "q_full", model_.nq), false);
        base_coupling_into(mass(), coupling());
        return base_jacobian_array();
    }

private:
    // crba (M, symmetrised as Python's pin.crba returns it) and, with `frame`, the frame Jacobian
    // in LOCAL_WORLD_ALIGNED, which also places the end-effector frame (data.oMf).
    void update(const ConstVectorMap& q_full, bool frame) {
        q_ = q_full;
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

    py::array_t<double> position_array() const {
        auto out = new_vector(3);
        vector_view(out) = position();
        return out;
    }

    py::array_t<double> rotation_array() const {
        auto out = new_matrix(3, 3);
        matrix_view(out) = rotation();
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

// x_dot_cmd = K [p_d - p; log3(R_d R^T)] + x_dot_d into ``twist`` (6).
inline void commanded_twist_into(const ConstVectorMap& desired_position, const ConstRotationMap& desired_rotation,
                                 const ConstVectorMap& feed_forward, const ConstVectorMap& position,
                                 const ConstRotationMap& rotation, double gain, VectorMap twist) {
    const Eigen::Matrix3d error = desired_rotation * rotation.transpose();
    twist.head<3>() = desired_position - position;
    twist.tail<3>() = pinocchio::log3(error);
    twist *= gain;
    twist += feed_forward;
}

// The loop of a whole run on the kinematic plant (loop.cpp).
void register_loop(py::module_& m);

}  // namespace kinematics
