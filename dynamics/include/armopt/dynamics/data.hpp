// The workspace of the dynamics algorithms (Pinocchio's Model/Data split): everything an algorithm
// writes lives here, sized once from the model, so the algorithms allocate nothing per call.
//
// The inertial parameters (masses and inertias from the densities) and the friction coefficients
// live here too, typed on the scalar: a DataTpl<ceres::Jet> seeded with Jet densities gives exact
// derivatives with respect to the densities without copying or reloading the Model.
#pragma once

#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/rotation.hpp"

#include <Eigen/Core>
#include <Eigen/LU>

#include <vector>

namespace armopt::dynamics {

template <class S>
struct DataTpl {
  using Scalar = S;
  using Vec2 = Eigen::Matrix<S, 2, 1>;
  using Vec3 = Eigen::Matrix<S, 3, 1>;
  using Vec6 = Eigen::Matrix<S, 6, 1>;
  using Mat3 = Eigen::Matrix<S, 3, 3>;
  using Mat6 = Eigen::Matrix<S, 6, 6>;
  using VecX = Eigen::Matrix<S, Eigen::Dynamic, 1>;
  using MatX = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
  using Mat6X = Eigen::Matrix<S, 6, Eigen::Dynamic>;
  using Mat5X = Eigen::Matrix<S, 5, Eigen::Dynamic>;
  using Vec5 = Eigen::Matrix<S, 5, 1>;

  explicit DataTpl(const Model& model);

  int n = 0;

  // ---- parameters (set from the model; change with setParameters) ----
  std::vector<S> mass;       // m_i (kg)
  std::vector<Vec3> inertia;  // diagonal of J_i in frame i (kg m^2)
  VecX friction;             // k_i per joint

  // ---- kinematics (forwardKinematics) ----
  std::vector<JointRotation<S>> rot;  // R_i^(i-1) with products specialised by axis (hot loops)
  std::vector<Mat3> R_in_parent;  // R_i^(i-1) as a matrix (the seed's R_2in1, ...): forwardKinematics
  std::vector<Vec3> o_in_parent;  // o_i^(i-1) = a_i + R_i^(i-1) b_i
  std::vector<Mat3> R_in0;        // R_i^0 (the seed's R_2in0, ...)
  std::vector<Vec3> o_in0;        // o_i^0, the centre of mass of link i in the world
  std::vector<Vec3> w;            // omega_{0,i}^i: angular velocity of link i, in frame i
  std::vector<Vec3> v;            // velocity of link i's centre of mass, in frame i

  // ---- articulated-body / Newton-Euler workspace (spatial vectors [angular; linear]) ----
  std::vector<Vec6> c;      // velocity-product accelerations
  std::vector<Vec6> pA;     // articulated bias forces
  std::vector<Mat6> IA;     // articulated inertias
  std::vector<Vec6> U;      // IA S
  std::vector<S> Dinv;      // 1 / (S^T IA S)
  std::vector<S> uu;        // tau - S^T pA
  std::vector<Vec6> acc;    // spatial accelerations (gravity as a fictitious base acceleration)
  std::vector<Vec6> force;  // spatial force of link i-1 on link i (RNEA), in frame i about o_i

  // ---- constraint (reaction-load) formulation workspace ----
  std::vector<Mat6X> C;     // d(Newton/m, Euler rows of link i)/d qdd (6 x n)
  std::vector<Vec6> hrow;   // right-hand side of link i's rows
  std::vector<Mat5X> Z;     // joint-i loads y_i = z_i + Z_i qdd during the elimination
  std::vector<Vec5> z;
  Mat6X work6;              // scratch for Q^T G
  MatX reduced_system;      // the n rows in qdd alone left after eliminating every load (not M(q))
  VecX reduced_rhs;
  Eigen::PartialPivLU<MatX> lu;

  // ---- outputs ----
  VecX qdd;                 // joint accelerations
  VecX tau;                 // joint torques (inverse dynamics)
  std::vector<Vec3> f;      // f_i: force of link i-1 on link i, in frame i-1 (N)
  std::vector<Vec2> r;      // r_i = S_i^T tau_i: constraint torque about the pin, in frame i-1 (N m)
};

using Data = DataTpl<double>;

// Sets the inertial parameters from link densities (n entries) and the friction coefficients (1
// shared entry or n). Masses and inertias are linear in the densities, so any scalar type works.
template <class S>
void setParameters(const Model& model, DataTpl<S>& data,
                   const Eigen::Matrix<S, Eigen::Dynamic, 1>& densities,
                   const Eigen::Matrix<S, Eigen::Dynamic, 1>& friction);

// Resets the parameters in `data` to the model's nominal densities and friction.
template <class S>
void resetParameters(const Model& model, DataTpl<S>& data);

}  // namespace armopt::dynamics

#include "armopt/dynamics/data.hxx"
