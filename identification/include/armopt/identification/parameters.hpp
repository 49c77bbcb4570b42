// Which of the arm's parameters a fit estimates, and how they map to the differentiable step's
// parameter vector p = (densities, friction entries) (step.hpp).
//
// The fitted parameters theta are held scaled, theta_j = value_j / scale_j with scale_j the
// model's value (1 N m s/rad for a friction the model sets to 0), so that every unknown the
// optimizer sees (theta ~ 1, initial states ~ rad and rad/s) has the same order of magnitude:
// Ceres' parameter tolerance is relative to the norm of the whole vector, and densities of
// ~3000 kg/m^3 next to k ~ 0.2 would otherwise end the fit long before k has converged.
//   p = fixed + G diag(scale) theta.
#pragma once

#include "armopt/dynamics/model.hpp"

#include <Eigen/Core>

#include <string>
#include <vector>

namespace armopt::identification {

enum class FrictionFit { None, Shared, PerJoint };

// What is estimated. Everything else stays at the model's values.
struct FitSpec {
  std::vector<bool> densities;  // one flag per link
  FrictionFit friction = FrictionFit::None;

  int count(int joints) const;
  bool empty() const;

  // Every density and the shared friction (or per-joint friction).
  static FitSpec all(int links, FrictionFit friction = FrictionFit::Shared);
  // Parses the command line's --fit: comma-separated names `friction` (one k shared by every
  // joint), `friction:per-joint` (one k per joint), `densities` (every link), `density<i>`
  // (1-based). Throws std::invalid_argument naming a bad entry and listing what is accepted.
  static FitSpec parse(const std::string& text, int links);
};

class ParameterMap {
 public:
  // Keeps a reference to `model`, which must outlive the map.
  ParameterMap(const dynamics::Model& model, const FitSpec& spec);
  ParameterMap(dynamics::Model&&, const FitSpec&) = delete;  // would dangle

  const dynamics::Model& model() const { return *model_; }
  const FitSpec& spec() const { return spec_; }
  // The step's friction layout: per joint when the fit or the model has one k per joint.
  bool stepFrictionPerJoint() const { return step_per_joint_; }
  int joints() const { return n_; }
  int np() const { return static_cast<int>(fixed_.size()); }  // the step's p
  int nf() const { return static_cast<int>(names_.size()); }  // fitted parameters
  int frictionEntries() const { return np() - n_; }

  // Names of the fitted parameters in theta's order: density<i> first (by link), then
  // `friction` (shared) or friction<i>.
  const std::vector<std::string>& names() const { return names_; }
  // For fitted parameter j: the link (density) or -1 (friction).
  int densityLink(int j) const { return link_[j]; }
  bool isFriction(int j) const { return link_[j] < 0; }

  const Eigen::VectorXd& scale() const { return scale_; }
  // theta (scaled) at the model's values: 1, or for a shared k fitted on a per-joint model the
  // mean of the model's k over their scale.
  Eigen::VectorXd nominalTheta() const;
  // Physical values <-> scaled theta.
  Eigen::VectorXd physical(const Eigen::VectorXd& theta) const { return scale_.cwiseProduct(theta); }
  Eigen::VectorXd scaled(const Eigen::VectorXd& values) const { return values.cwiseQuotient(scale_); }
  // The model's value of each fitted parameter (physical).
  Eigen::VectorXd modelValues() const { return physical(nominalTheta()); }
  // Lower bounds on theta: densities above 1e-3 of the model's (a massless link makes the mass
  // matrix singular), friction >= 0.
  Eigen::VectorXd lowerBounds() const;

  // p from theta (scaled).
  Eigen::VectorXd full(const Eigen::VectorXd& theta) const;
  void full(const Eigen::VectorXd& theta, Eigen::VectorXd& p) const;
  // dp/dtheta (np x nf), scale included.
  const Eigen::MatrixXd& jacobian() const { return dp_dtheta_; }

  // The fitted values written into a copy of the model (friction layout: per joint when the step's
  // layout is).
  dynamics::Model apply(const Eigen::VectorXd& theta) const;

 private:
  const dynamics::Model* model_;
  FitSpec spec_;
  int n_ = 0;
  bool step_per_joint_ = false;
  std::vector<std::string> names_;
  std::vector<int> link_;
  Eigen::VectorXd fixed_;       // p with the fitted entries set to 0
  Eigen::VectorXd scale_;
  Eigen::MatrixXd dp_dtheta_;  // G diag(scale)
  Eigen::VectorXd nominal_p_;
};

}  // namespace armopt::identification
