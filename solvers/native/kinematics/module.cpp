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
//   KinematicLoop               a run's control loop on the kinematic plant (loop.cpp)
//                                                         solvers.simulation.runner's loop
//
// A FloatingModel is immutable once built; a Workspace is not thread-safe (the Python side keeps
// one per thread, as it keeps one pinocchio.Data per thread). This module links against
// libpinocchio_default.so and libboost_serialization.so and finds them already loaded by
// `import pinocchio` (solvers/model.py imports pinocchio first; the loader matches them by soname).

#include "workspace.hpp"

#include <memory>
#include <string>

namespace {

using namespace kinematics;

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
    auto out = new_vector(6);
    commanded_twist_into(vector_arg(desired_position, "desired_position", 3),
                         rotation_arg(desired_rotation, "desired_rotation"), vector_arg(feed_forward, "feed_forward", 6),
                         vector_arg(position, "position", 3), rotation_arg(rotation, "rotation"), gain, vector_view(out));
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

    register_loop(m);
}
