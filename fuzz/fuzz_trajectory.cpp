// libFuzzer target: the trajectory reader of the arm layer, arm_optimal_control::readTrajectory
// (the CSV of `armopt optimize`, an initial guess), on arbitrary bytes, for arms of 1 to 3 joints;
// an accepted trajectory is then sampled by interpolateJointAngles (as plot and track do) at its
// ends, its middle and outside its span.
//
// A refusal is a std::exception (readTrajectory documents std::invalid_argument naming the file and
// line); anything else is a finding, as is a non-finite angle sampled from a finite trajectory.
#include "armopt/arm_optimal_control/trajectory_file.hpp"

#include <cstdlib>
#include <exception>

#include "fuzz_input.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace aoc = armopt::arm_optimal_control;
  const std::string path = armopt::fuzz::writeInput("trajectory.csv", data, size);
  for (int joints = 1; joints <= 3; ++joints) {
    try {
      const aoc::oc::Trajectory tr = aoc::readTrajectory(path, joints);
      const Eigen::Index last = tr.t.size() - 1;
      if (last < 1 || tr.x.rows() != 2 * joints || tr.x.cols() != tr.t.size() || tr.u.rows() != joints) std::abort();
      const double t0 = tr.t[0], t1 = tr.t[last];
      for (const double t : {t0 - 1.0, t0, 0.5 * t0 + 0.5 * t1, t1, t1 + 1.0})
        if (!aoc::interpolateJointAngles(tr, t).allFinite()) std::abort();
    } catch (const std::exception&) {
    }
  }
  return 0;
}
