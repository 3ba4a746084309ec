// What solvers._kinematics takes from Pinocchio's C++ API, and the one function of load.cpp.
//
// Compiled with PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION (setup.py): crba, computeFrameJacobian
// and integrate are then declared `extern template`, so these calls run the instances compiled
// into libpinocchio_default.so, the very code Python's `pinocchio` runs, rather than copies
// compiled here.

#pragma once

#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>

#include <string>

namespace kinematics {

// A Pinocchio model from the text of Python's `pin.Model.saveToString()` (boost serialization's
// text archive). In its own file: the archive's templates are most of this module's compile time,
// and in a file of their own they compile beside the rest (setup.py's ParallelCompile).
pinocchio::Model load_model(const std::string& text);

}  // namespace kinematics
