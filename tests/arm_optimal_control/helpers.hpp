// Shared by the arm trajectory-optimization tests: the shipped model and problem files.
#pragma once

#include "armopt/dynamics/model.hpp"

#include <string>

namespace armopt::arm_optimal_control::test {

// The shipped 3-link arm (examples/models/arm3.json).
inline dynamics::Model arm3() { return dynamics::loadModel(std::string(ARMOPT_SOURCE_DIR) + "/examples/models/arm3.json"); }

// examples/problems/<name>.json.
inline std::string problemPath(const std::string& name) {
  return std::string(ARMOPT_SOURCE_DIR) + "/examples/problems/" + name + ".json";
}

}  // namespace armopt::arm_optimal_control::test
