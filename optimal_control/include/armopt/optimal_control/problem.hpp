#pragma once
// What is to be solved, independent of the transcription: boundary conditions, bounds, final
// time, cost. See docs: docs/formats.md, "Problem file".

#include <limits>
#include <optional>
#include <vector>

#include <Eigen/Core>

namespace armopt::optimal_control {

/// Free final time: T is a decision variable in [min, max].
struct FreeTime {
  double min = 0.0;
  double max = 0.0;
  /// Starting value; NaN (the default) takes the midpoint of [min, max].
  double guess = std::numeric_limits<double>::quiet_NaN();
};

/// Cost = effort * integral(u'u dt) + time * T + peak * max_{i, nodes} |u_i|. Weights >= 0.
/// The integral uses the transcription's own quadrature (trapezoid rule, or Simpson's rule on
/// each Hermite-Simpson interval); the peak uses an epigraph variable s with -s <= u_i <= s at
/// every node, so it exists in the NLP only when its weight is positive.
struct CostWeights {
  double effort = 1.0;
  double time = 0.0;
  double peak = 0.0;
};

struct Problem {
  /// x(0), fixed: every entry must be finite.
  Eigen::VectorXd initial_state;
  /// x(T): NaN entries are free; an empty vector leaves the whole final state free.
  Eigen::VectorXd final_state;
  /// T when the final time is fixed (ignored when free_time is set).
  double duration = 1.0;
  std::optional<FreeTime> free_time;
  /// Bounds at every node (knots and midpoints); empty = unbounded; +-inf allowed per entry.
  /// x(0) and the fixed entries of x(T) must lie inside them.
  Eigen::VectorXd x_lower, x_upper, u_lower, u_upper;
  CostWeights cost;
};

/// Interval lengths as fractions of T: h_k = T * fractions[k]. Constructed from a number of
/// intervals (uniform) or from positive weights (normalized to sum 1), e.g. for mesh refinement.
struct Mesh {
  std::vector<double> fractions;
  Mesh(int intervals);                   // NOLINT(google-explicit-constructor): Mesh m = 50;
  Mesh(std::vector<double> weights);     // NOLINT(google-explicit-constructor)
  int intervals() const { return static_cast<int>(fractions.size()); }
};

/// Samples of a trajectory, in time order. Columns of x and u are nodes.
struct Trajectory {
  Eigen::VectorXd t;      // times, s
  Eigen::MatrixXd x;      // nx x nodes
  Eigen::MatrixXd u;      // nu x nodes
  std::vector<int> node;  // 0 = knot, 1 = Hermite-Simpson midpoint (may be empty for a guess)
};

}  // namespace armopt::optimal_control
