// Joint reaction-load limits as a path constraint of the transcription, and the peak loads of a
// solution replayed between the nodes.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/rnea_second_order.hpp"
#include "armopt/optimal_control/dynamics_interface.hpp"
#include "armopt/optimal_control/transcription.hpp"

namespace armopt::arm_optimal_control {

namespace oc = optimal_control;

/// Reaction-load limits at every node: one row per limited load, g = |f_i|^2 / F_i^2 <= 1 (force
/// of link i-1 on link i) or |r_i|^2 / R_i^2 <= 1 (constraint torque about the pin), the loads of
/// dynamics::constraintDynamics (docs/formats.md, "Tables"). The squared norm keeps g smooth where the
/// load vanishes; dividing by the squared limit keeps the row O(1) for Ipopt. Values: from
/// constraintDynamics. Derivatives up to 4 links: the loads are those of the RNEA at
/// a = qdd(x, u) (dynamics::jointReactions' route: the same loads), so with g(z) = G(q, qd, qdd(z))
///   Jacobian  dG/dy E + dG/da qdd_z                        (first-order forward differentiation),
///   Hessian   Z' W Z + sum_k dG/da_k d2 qdd_k/dz2            (second-order; ArmDynamics::hessian),
/// both EXACT to rounding. Beyond 4 links: Jacobian exact by Jets through constraintDynamics,
/// Hessian the interface's default APPROXIMATION (central differences of that Jacobian).
class JointLoadConstraint : public oc::PathConstraint {
 public:
  struct Row {
    int joint;     // 0-based
    bool torque;   // false: |f_i| (N); true: |r_i| (N m)
    double limit;  // F_i or R_i
  };
  /// force_limit, torque_limit: n entries each, +inf = none. `model` must outlive this.
  JointLoadConstraint(const dynamics::Model& model, const Eigen::VectorXd& force_limit,
                      const Eigen::VectorXd& torque_limit);
  JointLoadConstraint(dynamics::Model&&, const Eigen::VectorXd&, const Eigen::VectorXd&) = delete;
  ~JointLoadConstraint() override;

  int ng() const override { return static_cast<int>(rows_.size()); }
  void bounds(oc::VectorRef lower, oc::VectorRef upper) const override;
  void eval(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef g) const override;
  void jacobian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef g, oc::MatrixRef Gx,
                oc::MatrixRef Gu) const override;
  void hessian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, const oc::ConstVectorRef& lambda,
               oc::MatrixRef H) const override;
  bool hessianIsExact() const override;

  const std::vector<Row>& rows() const { return rows_; }
  /// |f_i| and |r_i| for every joint at (x, u) (n entries each).
  void loadNorms(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, Eigen::VectorXd& force,
                 Eigen::VectorXd& torque) const;

 private:
  struct Workspace;
  const dynamics::Model* model_;
  std::vector<Row> rows_;
  std::vector<dynamics::SquaredLoad> squared_;  // the rows as g = |load|^2 / limit^2
  std::unique_ptr<Workspace> ws_;
};

/// Peak reaction loads between the nodes: every interval is integrated from its first knot by the
/// accurate integrator (rtol) under the transcription's control interpolant, as localError does,
/// and sampled at `samples_per_interval` + 1 evenly spaced times (both ends included); at each
/// sample |f_i| and |r_i| come from the constraint formulation (probe.loadNorms). Returns the
/// largest per joint (n entries each). An interval whose integration fails gives +inf.
struct PeakLoads {
  Eigen::VectorXd force, torque;
};
PeakLoads replayedPeakLoads(const oc::Transcription& tr, const Eigen::VectorXd& z, const JointLoadConstraint& probe,
                            int samples_per_interval = 16, double rtol = 1e-10);


}  // namespace armopt::arm_optimal_control
