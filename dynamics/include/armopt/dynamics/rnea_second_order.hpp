// Second derivatives of the recursive Newton-Euler algorithm, exactly (to rounding).
//
// The RNEA of rnea.hpp (Featherstone, Rigid Body Dynamics Algorithms, 2008, Table 5.1, gravity as
// a base acceleration) redone on truncated second-order Taylor numbers ("hyper-dual" numbers:
// value, gradient and the upper triangle of the Hessian) in the 3n variables y = (q, qd, qdd). One
// pass gives a scalar function of the joint forces together with its gradient and Hessian in y;
// nested first-order Jets would need 3n passes for the same. The inertial parameters are those
// held in `data` (setParameters), so a changed density is seen here as everywhere else. Viscous
// friction is left out: linear in qd, it contributes nothing to second derivatives.
//
// Compiled for chains of 1 to kSecondOrderMaxLinks links (the number of variables is a template
// parameter); longer chains throw std::invalid_argument, and callers fall back to differences.
#pragma once

#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/model.hpp"

#include <Eigen/Core>

#include <span>

namespace armopt::dynamics {

inline constexpr int kSecondOrderMaxLinks = 4;

// W (3n x 3n) = Hessian in y = (q, qd, qdd) of g(y) = mu' tau_ID(q, qd, qdd), x = (q, qd).
void inverseDynamicsHessian(const Model& model, const Data& data, const Eigen::Ref<const Eigen::VectorXd>& x,
                            const Eigen::Ref<const Eigen::VectorXd>& qdd, const Eigen::Ref<const Eigen::VectorXd>& mu,
                            Eigen::MatrixXd& W);

// One weighted squared reaction load of the RNEA at (q, qd, qdd): weight |f_j|^2 (the force of
// link j-1 on link j) or weight |r_j|^2 (the constraint torque about the pin), as jointReactions
// reports them.
struct SquaredLoad {
  int joint = 0;        // 0-based
  bool torque = false;  // false: |f_j|^2; true: |r_j|^2
  double weight = 1.0;
};

// Gy (rows x 3n): the gradient of every row in y = (q, qd, qdd).
void squaredLoadGradient(const Model& model, const Data& data, std::span<const SquaredLoad> rows,
                         const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& qdd,
                         Eigen::MatrixXd& Gy);

// For G(y) = sum_r lambda_r g_r(y): W (3n x 3n) its Hessian in y and dG_dqdd (n) its gradient in qdd.
void squaredLoadHessian(const Model& model, const Data& data, std::span<const SquaredLoad> rows,
                        const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& qdd,
                        const Eigen::Ref<const Eigen::VectorXd>& lambda, Eigen::MatrixXd& W,
                        Eigen::VectorXd& dG_dqdd);

}  // namespace armopt::dynamics
