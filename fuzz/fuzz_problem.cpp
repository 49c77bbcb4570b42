// libFuzzer target: the problem file reader, arm_optimal_control::loadProblem, on arbitrary bytes.
//
// The problem is written to problems/problem.json of a scratch directory that also holds
// models/arm3.json (the default arm), so that the shipped problems' "model": "../models/arm3.json"
// resolves as it does in examples/. A refusal is a std::exception (loadProblem documents
// std::invalid_argument naming the file and key); anything else is a finding, as is an accepted
// problem whose state and control sizes disagree with its model's joints.
#include "armopt/arm_optimal_control/problem_file.hpp"
#include "armopt/dynamics/model.hpp"

#include <cstdlib>
#include <exception>

#include "fuzz_input.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const std::filesystem::path models = armopt::fuzz::scratch().path() / "models";
  std::filesystem::create_directories(models);
  armopt::dynamics::saveModel(armopt::dynamics::defaultArm(), (models / "arm3.json").string());
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace aoc = armopt::arm_optimal_control;
  const std::string path = armopt::fuzz::writeInput("problems/problem.json", data, size);
  try {
    const aoc::ArmProblem problem = aoc::loadProblem(path);
    const int n = problem.joints();
    if (n < 1 || problem.joint_force_limit.size() != n || problem.joint_torque_limit.size() != n) std::abort();
  } catch (const std::exception&) {
  }
  return 0;
}
