#pragma once
// Direct collocation: the optimal control problem becomes a sparse NLP
//
//     min_z  J(z)   s.t.  z_lo <= z <= z_hi,   g_lo <= g(z) <= g_hi.
//
// As in Drake's trajectory_optimization::DirectCollocation (which derives from MultipleShooting),
// a base class owns the decision variables, the bounds, the costs and the NLP's derivatives;
// each subclass adds its defect constraints. Here a subclass does so declaratively: it gives the
// number of nodes per interval and a stencil per defect, and the base evaluates, differentiates
// and scales them. References for both schemes:
//   J. T. Betts, Practical Methods for Optimal Control and Estimation Using Nonlinear
//     Programming, 2nd ed., SIAM 2010, ch. 4 (trapezoidal and Hermite-Simpson, separated form);
//   M. Kelly, An Introduction to Trajectory Optimization: How to Do Your Own Direct Collocation,
//     SIAM Review 59(4):849-904, 2017, sections 3-4 and appendix E (the cart-pole).
//
// Decision vector z, node by node (node j = knot k for trapezoidal; for Hermite-Simpson node 2k is
// knot k and node 2k+1 the midpoint of interval k):
//     [x_0 u_0 | x_1 u_1 | ... | x_{M-1} u_{M-1} | T (free final time only) | s (peak cost only)]
// Constraints g: all defects (interval by interval, nx rows per defect), then the path constraints
// (ng rows per node), then the peak epigraph (per node and control: u_i - s <= 0, u_i + s >= 0).
//
// Every defect is a stencil  d = sum_t ( a_t x_{j_t} + b_t h_k f(x_{j_t}, u_{j_t}) ),
// h_k = T * tau_k, over the nodes j_t of one interval, so it couples neighbouring knots only.
//
// Evaluation is const and allocates small temporaries; one object may serve one solver at a time.

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "armopt/optimal_control/dynamics_interface.hpp"
#include "armopt/optimal_control/problem.hpp"

namespace armopt::optimal_control {

/// A quadratic tracking cost, added to the problem's weighted cost (as in model predictive control:
/// J. B. Rawlings, D. Q. Mayne, M. M. Diehl, Model Predictive Control: Theory, Computation, and
/// Design, 2nd ed., Nob Hill 2017, §1.3 and §2.2):
///     int (x - x_ref)' Q (x - x_ref) + (u - u_ref)' R (u - u_ref) dt  +  (x(T) - x_ref(T))' Qf (x(T) - x_ref(T)),
/// the integral by the transcription's own quadrature over the nodes, the references given per node.
struct TrackingCost {
  Eigen::MatrixXd Q, R, Qf;      // nx x nx, nu x nu, nx x nx; symmetric positive semi-definite
  Eigen::MatrixXd x_ref, u_ref;  // nx x nodes(), nu x nodes()
};

class Transcription {
 public:
  /// The collocation schemes below.
  enum class Method { Trapezoidal, HermiteSimpson };
  /// "trapezoidal" / "hermite-simpson": the names of the problem and duals files.
  static std::string_view methodName(Method method);
  /// The inverse of methodName; throws std::invalid_argument naming the accepted names.
  static Method methodFromName(std::string_view name);

  virtual ~Transcription() = default;

  virtual Method method() const = 0;
  /// methodName(method()).
  std::string name() const { return std::string(methodName(method())); }
  /// Order of accuracy of the state in the interval length h (local error O(h^(order+1))).
  virtual int order() const = 0;
  /// Control interpolant on interval k at sigma = (t - t_k) / h_k in [0, 1], as the scheme
  /// assumes it (linear for trapezoidal, quadratic through u_k, u_mid, u_k+1 for
  /// Hermite-Simpson). For the local error of the next increment.
  virtual void control(const ConstVectorRef& z, int interval, double sigma, VectorRef u) const = 0;

  // ---- sizes and layout ----
  int nx() const { return nx_; }
  int nu() const { return nu_; }
  int ng() const { return ng_; }
  int intervals() const { return mesh_.intervals(); }
  int nodesPerInterval() const { return p_; }
  int nodes() const { return intervals() * p_ + 1; }
  int knotNode(int k) const { return k * p_; }
  int numVariables() const { return n_; }
  int numConstraints() const { return m_; }
  int numDefectRows() const { return defect_rows_; }
  bool freeTime() const { return problem_.free_time.has_value(); }
  bool hasPeak() const { return peak_index_ >= 0; }
  int stateIndex(int node) const { return node * (nx_ + nu_); }
  int controlIndex(int node) const { return node * (nx_ + nu_) + nx_; }
  int timeIndex() const { return time_index_; }  // -1 when T is fixed
  int peakIndex() const { return peak_index_; }  // -1 without a peak cost

  const Problem& problem() const { return problem_; }
  const Mesh& mesh() const { return mesh_; }
  const ContinuousDynamics& dynamics() const { return *dynamics_; }
  const PathConstraint* pathConstraint() const { return path_; }

  double finalTime(const ConstVectorRef& z) const;
  Eigen::VectorXd nodeTimes(const ConstVectorRef& z) const;

  // ---- the NLP ----
  /// Sizes numVariables() / numConstraints(); a missing side is +-infinity.
  void variableBounds(VectorRef lower, VectorRef upper) const;
  void constraintBounds(VectorRef lower, VectorRef upper) const;

  double cost(const ConstVectorRef& z) const;
  void costGradient(const ConstVectorRef& z, VectorRef grad) const;
  void constraints(const ConstVectorRef& z, VectorRef g) const;

  /// Constraint Jacobian in triplet form (0-based, no duplicates), assembled block by block from
  /// ContinuousDynamics::jacobian (and PathConstraint::jacobian) at each node.
  const std::vector<int>& jacobianRows() const { return jac_rows_; }
  const std::vector<int>& jacobianCols() const { return jac_cols_; }
  void jacobianValues(const ConstVectorRef& z, VectorRef values) const;

  /// Lower triangle (row >= col) of the Hessian of the Lagrangian
  ///   obj_factor * J(z) + lambda' g(z):
  /// one dense (nx+nu) block per node, plus the row of T with free final time. Exact for the
  /// cost and the stencils; the dynamics' and path constraint's part is as exact as their
  /// hessian() (see hessianIsExact()).
  const std::vector<int>& hessianRows() const { return hes_rows_; }
  const std::vector<int>& hessianCols() const { return hes_cols_; }
  /// constraint_curvature false: the cost's part alone (the Gauss-Newton approximation).
  void hessianValues(const ConstVectorRef& z, double obj_factor, const ConstVectorRef& lambda,
                      VectorRef values, bool constraint_curvature = true) const;
  bool hessianIsExact() const;

  /// Largest |defect| (unscaled, state units) at z.
  double maxDefect(const ConstVectorRef& z) const;
  /// The same rows times constraintScaling(z) (1/h_k): the units Ipopt's tol applies to with
  /// the "defects" scaling (an average rate over the interval, state units per second).
  double maxScaledDefect(const ConstVectorRef& z) const;
  /// Scaling factors for g: 1/h_k on the rows of interval k's defects (h_k at z's final time),
  /// 1 elsewhere. A defect is then an average rate (x_k+1 - x_k)/h_k - mean f, O(1) however fine
  /// the mesh.
  Eigen::VectorXd constraintScaling(const ConstVectorRef& z) const;

  // ---- receding horizon: what changes between solves of one NLP (model predictive control) ----
  /// Replaces x(0), the fixed first node, in place (no rebuild). Unlike the constructor it does not
  /// check x0 against the state bounds: a measured state may lie just outside them, and only node 0
  /// is fixed to it.
  void setInitialState(const ConstVectorRef& x0);
  /// Adds (or replaces) a tracking cost. Refused with free final time (the node times, and so the
  /// references, would move with T), for sizes that do not fit and for non-finite entries.
  void setTrackingCost(TrackingCost cost);
  /// Replaces the references of the tracking cost in place (same sizes; no reallocation).
  void setTrackingReference(const Eigen::Ref<const Eigen::MatrixXd>& x_ref, const Eigen::Ref<const Eigen::MatrixXd>& u_ref);
  /// Replaces the terminal weight Qf of the tracking cost in place (nx x nx).
  void setTerminalWeight(const Eigen::Ref<const Eigen::MatrixXd>& Qf);
  /// The tracking cost, or null.
  const TrackingCost* trackingCost() const { return tracking_.Q.size() ? &tracking_ : nullptr; }

  // ---- guesses and results ----
  /// Linear guess: states interpolated in time from x(0) to x(T) (free entries of x(T) take the
  /// initial value), controls zero, T at FreeTime::guess, s = 0.
  Eigen::VectorXd initialGuess() const;
  /// A given trajectory, interpolated linearly in time at the nodes (held beyond its ends). With
  /// free final time T starts at the trajectory's last time (clamped to the bounds).
  Eigen::VectorXd initialGuess(const Trajectory& guess) const;
  /// States and controls at every node with their times (node = 0 knot, 1 midpoint).
  Trajectory trajectory(const ConstVectorRef& z) const;

 protected:
  /// One term a x_j + b h f(x_j, u_j) of a defect; node_offset is j - k * nodes_per_interval.
  struct DefectTerm {
    int node_offset;
    double a;
    double b;
  };
  struct Scheme {
    int nodes_per_interval;                        // 1 (knots only) or 2 (knots and midpoints)
    std::vector<std::vector<DefectTerm>> defects;  // nx rows each, per interval
    std::vector<double> quadrature;                // weights (times h) at offsets 0..p
  };
  Transcription(const ContinuousDynamics& dynamics, Problem problem, Mesh mesh,
                const PathConstraint* path, Scheme scheme);

 private:
  struct NodeData;
  NodeData evaluateNodes(const ConstVectorRef& z, bool derivatives) const;
  int assembleJacobian(const NodeData* data, double T, int* rows, int* cols, double* values) const;
  void defects(const ConstVectorRef& z, const NodeData& data, VectorRef g) const;

  const ContinuousDynamics* dynamics_;
  const PathConstraint* path_;
  Problem problem_;
  Mesh mesh_;
  Scheme scheme_;
  int nx_, nu_, ng_, p_;
  int n_ = 0, m_ = 0, defect_rows_ = 0, path_row0_ = 0, peak_row0_ = 0;
  int time_index_ = -1, peak_index_ = -1;
  BoolMatrix pattern_;                // [A B] structural non-zeros
  Eigen::VectorXd node_fraction_;     // per node: t_j / T
  Eigen::VectorXd quad_weight_;       // per node: cost weight c_j (integral = T sum c_j L_j)
  Eigen::VectorXd path_lower_, path_upper_;
  std::vector<int> jac_rows_, jac_cols_, hes_rows_, hes_cols_;
  TrackingCost tracking_;             // empty Q = none
};

/// Trapezoidal collocation (Betts ch. 4; Kelly sec. 3): knots only, control linear between
/// knots, defect x_k+1 - x_k - h/2 (f_k + f_k+1) = 0, cost by the trapezoid rule.
/// Second order: the state's error is O(h^2).
class TrapezoidalCollocation : public Transcription {
 public:
  TrapezoidalCollocation(const ContinuousDynamics& dynamics, Problem problem, Mesh mesh,
                         const PathConstraint* path = nullptr);
  Method method() const override { return Method::Trapezoidal; }
  int order() const override { return 2; }
  void control(const ConstVectorRef& z, int interval, double sigma, VectorRef u) const override;
};

/// Hermite-Simpson collocation, separated form (Betts ch. 4; Kelly sec. 4): states and
/// controls at knots and midpoints are all variables;
///   midpoint (Hermite) defect  x_m - (x_k + x_k+1)/2 - h/8 (f_k - f_k+1) = 0,
///   Simpson defect             x_k+1 - x_k - h/6 (f_k + 4 f_m + f_k+1) = 0;
/// the control is the quadratic through u_k, u_m, u_k+1; the cost by Simpson's rule
/// h/6 (L_k + 4 L_m + L_k+1). Fourth order in the state: O(h^4).
class HermiteSimpsonCollocation : public Transcription {
 public:
  HermiteSimpsonCollocation(const ContinuousDynamics& dynamics, Problem problem, Mesh mesh,
                            const PathConstraint* path = nullptr);
  Method method() const override { return Method::HermiteSimpson; }
  int order() const override { return 4; }
  void control(const ConstVectorRef& z, int interval, double sigma, VectorRef u) const override;
};

/// The transcription of `method` (TrapezoidalCollocation or HermiteSimpsonCollocation). The
/// dynamics and the path constraint are kept by reference: they must outlive it.
std::unique_ptr<Transcription> makeTranscription(Transcription::Method method, const ContinuousDynamics& dynamics,
                                                 Problem problem, Mesh mesh, const PathConstraint* path = nullptr);

}  // namespace armopt::optimal_control
