// kinematics::load_model (pinocchio.hpp): the model crosses from Python as boost serialization text.

#include "pinocchio.hpp"

#include <pinocchio/serialization.hpp>

#include <stdexcept>

namespace kinematics {

pinocchio::Model load_model(const std::string& text) {
    pinocchio::Model model;
    try {
        model.loadFromString(text);
    } catch (const std::exception& error) {
        throw std::invalid_argument(std::string("not a serialized Pinocchio model: ") + error.what());
    }
    return model;
}

}  // namespace kinematics
