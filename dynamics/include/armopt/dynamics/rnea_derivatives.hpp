// First derivatives of the recursive Newton-Euler algorithm (rnea.hpp) at fixed accelerations:
//
//   dtau = d tau_ID(q, qd, qdd) / d(q, qd)   (n x 2n, columns [d/dq | d/dqd], viscous friction
//   included).
//
// With the identity of the forward and the inverse dynamics (Carpentier & Mansard, "Analytical
// derivatives of rigid body dynamics algorithms", RSS 2018) this gives dqdd/d(q, qd) = -M^-1 dtau
// at qdd = FD(q, qd, u). Two implementations:
//
// - inverseDynamicsDerivatives: analytic, in the spirit of Carpentier & Mansard's derivation
//   (differentiate the RNEA's recursions rather than run it on dual numbers), here as a
//   forward-mode recursion over the revolute joints in the links' own (CoM) frames. With
//   s_i = [axis; axis x b] the joint's motion subspace and X_i(q_i) the parent-to-link motion
//   transform, dX_i/dq_i = -(s_i x) X_i (the rotation's derivative is the cross product with the
//   axis), hence for the link velocities v, accelerations a and transmitted forces F
//     dv_i = X_i dv_(i-1) + dq_i (v_i x s_i) + s_i dqd_i,
//     da_i = X_i da_(i-1) + dq_i (X_i a_(i-1)) x s_i + (dv_i x s_i) qd_i + (v_i x s_i) dqd_i,
//     df_i = I_i da_i + dv_i x* I_i v_i + v_i x* I_i dv_i,
//     dF_i = df_i + X_c^T dF_c + dq_c X_c^T (s_c x* F_c)   (c = i + 1),
//     dtau_i = s_i . dF_i + k_i dqd_i,
//   all 2n directions at once, side by side as the rows of 2n x 6 tangents (fixed-size for n = 3,
//   the default arm), so the recursions vectorize across directions, as a Jet pass's lanes do;
//   each direction's seed enters at its own joint (the links before it do not move). O(n^2). Templated on the scalar; the
//   double form is compiled once in the library. The parameters (masses, inertias, friction) are those held in `data`
//   (setParameters), as for every algorithm of this module. Returns dtau; also leaves data.tau
//   and the RNEA's other outputs at (q, qd, qdd). Allocation-free (the workspace is sized once).
// - InverseDynamicsDerivatives: the same by ceres::Jet forward differentiation with
//   DifferentiableStep's lanes (step.hpp), so the one compiled Jet recursion serves both; exact to
//   rounding too, kept as the independent reference of the analytic form.
#pragma once

#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/model.hpp"

#include <Eigen/Core>

#include <memory>
#include <type_traits>
#include <vector>

namespace armopt::dynamics {

// What the analytic derivatives keep besides Data (sized once from the model): per link, and the
// tangents of all 2n directions side by side ("lanes": 2n x 6, row c the direction c, so each
// component's lanes are contiguous and the recursions vectorize across directions).
template <class S>
struct RneaDerivativeWorkspace {
  using Vec6 = Eigen::Matrix<S, 6, 1>;
  using Lanes = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic>;
  explicit RneaDerivativeWorkspace(const Model& model)
      : s(static_cast<std::size_t>(model.nq())),
        vxs(static_cast<std::size_t>(model.nq()), Vec6::Zero()),
        dforce(static_cast<std::size_t>(model.nq()), Vec6::Zero()),
        dV{Lanes::Zero(2 * model.nq(), 6), Lanes::Zero(2 * model.nq(), 6)},
        dA{Lanes::Zero(2 * model.nq(), 6), Lanes::Zero(2 * model.nq(), 6)},
        dF{Lanes::Zero(2 * model.nq(), 6), Lanes::Zero(2 * model.nq(), 6)},
        df(Lanes::Zero(2 * model.nq(), 6 * model.nq())) {
    for (int i = 0; i < model.nq(); ++i) {
      const Link& l = model.links[static_cast<std::size_t>(i)];
      s[static_cast<std::size_t>(i)] << l.axis, l.axis.cross(l.b);
    }
  }
  std::vector<Eigen::Matrix<double, 6, 1>> s;  // the motion subspaces [axis; axis x b] (constants)
  std::vector<Vec6> vxs;  // v_i x s_i: dv_i/dq_i and da_i/dqd_i
  std::vector<Vec6> dforce;  // link i's own force from the accelerations (fromBias)
  Lanes dV[2], dA[2], dF[2];  // the tangents of v_i, a_i, F_i (two buffers: a transform's input and output)
  Lanes df;                   // link i's own force tangents in columns 6i .. 6i + 5
};

namespace generic {
template <class S, class VecQ, class VecV, class VecA, class Out>
void inverseDynamicsDerivatives(const Model& model, DataTpl<S>& data, RneaDerivativeWorkspace<S>& ws,
                                const Eigen::MatrixBase<VecQ>& q, const Eigen::MatrixBase<VecV>& qd,
                                const Eigen::MatrixBase<VecA>& qdd, Eigen::MatrixBase<Out>& dtau);
template <class S, class VecV, class VecA, class Out>
void inverseDynamicsDerivativesFromBias(const Model& model, DataTpl<S>& data, RneaDerivativeWorkspace<S>& ws,
                                        const Eigen::MatrixBase<VecV>& qd, const Eigen::MatrixBase<VecA>& qdd,
                                        Eigen::MatrixBase<Out>& dtau);
}  // namespace generic

// dtau must be n x 2n (throws std::invalid_argument otherwise, or on a wrong q, qd, qdd size).
void inverseDynamicsDerivatives(const Model& model, Data& data, RneaDerivativeWorkspace<double>& ws,
                                const Eigen::Ref<const Eigen::VectorXd>& q, const Eigen::Ref<const Eigen::VectorXd>& qd,
                                const Eigen::Ref<const Eigen::VectorXd>& qdd, Eigen::Ref<Eigen::MatrixXd> dtau);

// The same when `data` already holds the RNEA at (q, qd, 0) (inverseDynamics with zero
// accelerations, as for the bias b(q, qd) just before): its rotations, velocities and forces are
// reused and only the accelerations' share is added (one O(n) pass without sincos instead of a
// whole RNEA). Also leaves data.tau = tau_ID(q, qd, qdd).
void inverseDynamicsDerivativesFromBias(const Model& model, Data& data, RneaDerivativeWorkspace<double>& ws,
                                        const Eigen::Ref<const Eigen::VectorXd>& qd,
                                        const Eigen::Ref<const Eigen::VectorXd>& qdd, Eigen::Ref<Eigen::MatrixXd> dtau);

template <class S, class VecQ, class VecV, class VecA, class Out>
  requires(!std::is_same_v<S, double>)
inline void inverseDynamicsDerivatives(const Model& model, DataTpl<S>& data, RneaDerivativeWorkspace<S>& ws,
                                       const Eigen::MatrixBase<VecQ>& q, const Eigen::MatrixBase<VecV>& qd,
                                       const Eigen::MatrixBase<VecA>& qdd, Eigen::MatrixBase<Out>& dtau) {
  generic::inverseDynamicsDerivatives(model, data, ws, q, qd, qdd, dtau);
}

class InverseDynamicsDerivatives {
 public:
  // Keeps a reference to `model`, which must outlive this object.
  explicit InverseDynamicsDerivatives(const Model& model);
  InverseDynamicsDerivatives(Model&&) = delete;  // would dangle
  ~InverseDynamicsDerivatives();
  InverseDynamicsDerivatives(InverseDynamicsDerivatives&&) noexcept;
  InverseDynamicsDerivatives& operator=(InverseDynamicsDerivatives&&) noexcept;

  // dtau (resized to n x 2n on first use) at x = (q, qd) and the accelerations qdd (n), at the
  // model's nominal densities and friction.
  void compute(const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& qdd,
               Eigen::MatrixXd& dtau);

 private:
  struct Workspace;
  const Model* model_;
  std::unique_ptr<Workspace> ws_;
};

}  // namespace armopt::dynamics

#include "armopt/dynamics/rnea_derivatives.hxx"
