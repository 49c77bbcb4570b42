// The files `armopt optimize` writes beside each other (docs/formats.md): the trajectory CSV and
// the multipliers of its solve (the duals JSON), and their readers.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "armopt/core/io.hpp"
#include "armopt/optimal_control/ipopt_solver.hpp"
#include "armopt/optimal_control/problem.hpp"
#include "armopt/optimal_control/result.hpp"
#include "armopt/optimal_control/transcription.hpp"

namespace armopt::arm_optimal_control {

namespace oc = optimal_control;

/// Trajectory CSV of `armopt optimize`: t, q1..qn, qd1..qdn, u1..un, node (written whole or not
/// at all, 17 significant digits).
void writeTrajectory(const std::string& path, const oc::Trajectory& trajectory, int joints);
/// Reads t, q1..qn, qd1..qdn, u1..un and the optional node column (other columns are ignored);
/// refuses, naming the file and line, fewer than two rows, times that do not increase, a node
/// other than 0 (knot) or 1 (midpoint), and a column q(n+1) (the trajectory of a longer arm).
oc::Trajectory readTrajectory(const std::string& path, int joints, const core::CsvOptions& options = {});

/// q(t) of an arm trajectory (x = (q, qd)) by the cubic Hermite interpolant through consecutive
/// rows' q and qd; on a Hermite-Simpson trajectory this is the transcription's own state cubic
/// (the midpoints lie on it). Clamped to the first and last rows outside [t_0, t_end].
Eigen::VectorXd interpolateJointAngles(const oc::Trajectory& trajectory, double t);

/// The multipliers of a solve, saved beside its trajectory CSV so that a warm start from that
/// file is a primal-dual one and stays at its optimum (docs/formats.md, "Duals JSON"). They
/// belong to one NLP: the transcription method, the mesh and the variable layout (sizes, free
/// final time, peak variable), all recorded and checked before use.
struct SavedDuals {
  std::string source;  // the file, for messages
  oc::Transcription::Method method = oc::Transcription::Method::HermiteSimpson;
  std::vector<double> mesh;  // interval lengths as fractions of T
  int variables = 0, constraints = 0;
  bool success = false;  // of the solve that produced them (a failed one is not used)
  Eigen::VectorXd z;     // the primal point, exactly (the CSV's values, in NLP order)
  oc::Duals duals;
};
/// "traj.csv" -> "traj.duals.json" (any other name: + ".duals.json").
std::string dualsPathFor(const std::string& trajectory_path);
/// Writes whole or not at all (17 significant digits: exact round trip).
void writeDuals(const std::string& path, oc::Transcription::Method method, const std::vector<double>& mesh,
                const oc::Result& result);
/// Reads and checks the structure; throws std::invalid_argument naming the file and the key.
SavedDuals readDuals(const std::string& path);

}  // namespace armopt::arm_optimal_control
