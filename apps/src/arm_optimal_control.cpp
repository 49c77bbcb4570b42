#include "armopt/app/arm_optimal_control.hpp"
#include "armopt/app/json.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <optional>
#include <random>
#include <span>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>
#include <ceres/jet.h>
#include <nlohmann/json.hpp>

#include "armopt/dynamics/constraint_dynamics.hpp"
#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/integrators.hpp"
#include "armopt/dynamics/io.hpp"
#include "armopt/dynamics/rnea.hpp"
#include "armopt/optimal_control/nlopt_solver.hpp"

namespace armopt::app {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// The central-difference step of the optimal_control interface (cbrt(eps) max(1, |z|)), made
// exactly representable.
double difference_step(double z) {
  static const double rel = std::cbrt(std::numeric_limits<double>::epsilon());
  const double h = rel * std::max(1.0, std::abs(z));
  volatile double zh = z + h;
  return zh - z;
}

}  // namespace

// ======================= second derivatives of the RNEA =======================
//
// A truncated second-order Taylor number in N variables ("hyper-dual"): value, gradient and the
// upper triangle of the Hessian, propagated exactly through +, -, * and sin/cos. Plain arrays and
// loops the compiler unrolls; constants stay double (a scaling, not a product).
namespace {

template <int N, int O>
struct HD {
  static constexpr int NH = O == 2 ? N * (N + 1) / 2 : 0;  // order 1: no Hessian part
  double v = 0.0;
  std::array<double, N> g{};
  std::array<double, NH> h{};
};

template <int N, int O>
inline HD<N, O> operator+(const HD<N, O>& a, const HD<N, O>& b) {
  HD<N, O> r;
  r.v = a.v + b.v;
  for (int i = 0; i < N; ++i) r.g[i] = a.g[i] + b.g[i];
  for (int i = 0; i < HD<N, O>::NH; ++i) r.h[i] = a.h[i] + b.h[i];
  return r;
}
template <int N, int O>
inline HD<N, O> operator-(const HD<N, O>& a, const HD<N, O>& b) {
  HD<N, O> r;
  r.v = a.v - b.v;
  for (int i = 0; i < N; ++i) r.g[i] = a.g[i] - b.g[i];
  for (int i = 0; i < HD<N, O>::NH; ++i) r.h[i] = a.h[i] - b.h[i];
  return r;
}
template <int N, int O>
inline HD<N, O> operator*(double c, const HD<N, O>& a) {
  HD<N, O> r;
  r.v = c * a.v;
  for (int i = 0; i < N; ++i) r.g[i] = c * a.g[i];
  for (int i = 0; i < HD<N, O>::NH; ++i) r.h[i] = c * a.h[i];
  return r;
}
template <int N, int O>
inline HD<N, O>& operator+=(HD<N, O>& a, const HD<N, O>& b) {
  a.v += b.v;
  for (int i = 0; i < N; ++i) a.g[i] += b.g[i];
  for (int i = 0; i < HD<N, O>::NH; ++i) a.h[i] += b.h[i];
  return a;
}
// a += c b (c constant); skipped when c == 0 (axes and offsets are mostly zeros).
template <int N, int O>
inline void axpy(HD<N, O>& a, double c, const HD<N, O>& b) {
  if (c == 0.0) return;
  a.v += c * b.v;
  for (int i = 0; i < N; ++i) a.g[i] += c * b.g[i];
  for (int i = 0; i < HD<N, O>::NH; ++i) a.h[i] += c * b.h[i];
}
template <int N, int O>
inline HD<N, O> operator*(const HD<N, O>& a, const HD<N, O>& b) {
  HD<N, O> r;
  r.v = a.v * b.v;
  for (int i = 0; i < N; ++i) r.g[i] = a.v * b.g[i] + b.v * a.g[i];
  if constexpr (O == 2) {
    int k = 0;
    for (int i = 0; i < N; ++i)
      for (int j = i; j < N; ++j, ++k) r.h[k] = a.v * b.h[k] + b.v * a.h[k] + a.g[i] * b.g[j] + a.g[j] * b.g[i];
  }
  return r;
}

template <int N, int O>
using HV3 = std::array<HD<N, O>, 3>;

template <int N, int O>
inline HV3<N, O> operator+(const HV3<N, O>& a, const HV3<N, O>& b) {
  return {a[0] + b[0], a[1] + b[1], a[2] + b[2]};
}
template <int N, int O>
inline HV3<N, O> cross(const HV3<N, O>& a, const HV3<N, O>& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
// c x v with c constant.
template <int N, int O>
inline HV3<N, O> cross(const Eigen::Vector3d& c, const HV3<N, O>& v) {
  HV3<N, O> r;
  axpy(r[0], c[1], v[2]);
  axpy(r[0], -c[2], v[1]);
  axpy(r[1], c[2], v[0]);
  axpy(r[1], -c[0], v[2]);
  axpy(r[2], c[0], v[1]);
  axpy(r[2], -c[1], v[0]);
  return r;
}
template <int N, int O>
inline HV3<N, O> scaled(const Eigen::Vector3d& c, const HD<N, O>& s) {  // c s
  return {c[0] * s, c[1] * s, c[2] * s};
}

// A function of one variable (lane) only: value, first and second derivative. Products with it
// cost a scaling plus one row of cross terms instead of a full HD product.
struct Uni {
  double v = 0.0, d1 = 0.0, d2 = 0.0;
  int lane = 0;
};
template <int N>
constexpr int tri(int i, int j) {  // index of h(i, j), i <= j
  return i * N - i * (i - 1) / 2 + (j - i);
}
template <int N, int O>
inline HD<N, O> operator*(const Uni& a, const HD<N, O>& b) {
  HD<N, O> r;
  const int L = a.lane;
  r.v = a.v * b.v;
  for (int i = 0; i < N; ++i) r.g[i] = a.v * b.g[i];
  r.g[L] += a.d1 * b.v;
  for (int k = 0; k < HD<N, O>::NH; ++k) r.h[k] = a.v * b.h[k];
  if constexpr (O == 2) {
    if (a.d1 != 0.0) {
      for (int j = L; j < N; ++j) r.h[tri<N>(L, j)] += a.d1 * b.g[j];
      for (int i = 0; i <= L; ++i) r.h[tri<N>(i, L)] += a.d1 * b.g[i];
    }
    r.h[tri<N>(L, L)] += a.d2 * b.v;
  }
  return r;
}
using Uni3 = std::array<Uni, 3>;

// a x b with b constant.
template <int N, int O>
inline HV3<N, O> cross(const HV3<N, O>& a, const Eigen::Vector3d& b) {
  HV3<N, O> r;
  axpy(r[0], b[2], a[1]);
  axpy(r[0], -b[1], a[2]);
  axpy(r[1], b[0], a[2]);
  axpy(r[1], -b[2], a[0]);
  axpy(r[2], b[1], a[0]);
  axpy(r[2], -b[0], a[1]);
  return r;
}
// a x b with b univariate (all components in the same lane).
template <int N, int O>
inline HV3<N, O> cross(const HV3<N, O>& a, const Uni3& b) {
  return {b[2] * a[1] - b[1] * a[2], b[0] * a[2] - b[2] * a[0], b[1] * a[0] - b[0] * a[1]};
}
template <int N, int O>
inline HV3<N, O> scale(const Uni& s, const HV3<N, O>& a) {
  return {s * a[0], s * a[1], s * a[2]};
}

// Rot(k, q) = k k' + cos q (I - k k') + sin q [k]x; cos q and sin q are univariate in q's lane.
template <int N, int O>
struct HRot {
  Eigen::Vector3d k;
  Uni c, s;
  int axis = -1;      // 0, 1, 2 for +-x, +-y, +-z; -1 for another axis
  double sign = 1.0;  // of the coordinate axis
  HRot(const Eigen::Vector3d& unit_axis, double q, int lane) : k(unit_axis) {
    const double cq = std::cos(q), sq = std::sin(q);
    c = {cq, -sq, -cq, lane};
    s = {sq, cq, -sq, lane};
    for (int a = 0; a < 3; ++a)
      if (std::abs(k[a]) == 1.0) {
        axis = a;
        sign = k[a];
      }
  }
  // R v (transpose = false) or R' v (transpose = true).
  HV3<N, O> apply(const HV3<N, O>& v, bool transpose) const {
    const double t = transpose ? -1.0 : 1.0;
    if (axis >= 0) {
      const int a = axis, b = (a + 1) % 3, cc = (a + 2) % 3;
      const double sg = sign * t;  // R v: [v_b, v_c] -> [c v_b - s v_c, s v_b + c v_c]
      HV3<N, O> r;
      r[a] = v[a];
      if (sg > 0) {
        r[b] = c * v[b] - s * v[cc];
        r[cc] = s * v[b] + c * v[cc];
      } else {
        r[b] = c * v[b] + s * v[cc];
        r[cc] = c * v[cc] - s * v[b];
      }
      return r;
    }
    HD<N, O> kv;
    for (int j = 0; j < 3; ++j) axpy(kv, k[j], v[j]);
    const HV3<N, O> kxv = cross(k, v);
    HV3<N, O> r;
    for (int j = 0; j < 3; ++j) {
      HD<N, O> perp = v[j];
      axpy(perp, -k[j], kv);
      r[j] = c * perp + t * (s * kxv[j]);
      axpy(r[j], k[j], kv);
    }
    return r;
  }
  // R v for constant v: univariate.
  Uni3 apply(const Eigen::Vector3d& v, bool transpose) const {
    const double t = transpose ? -1.0 : 1.0;
    const double kv = k.dot(v);
    const Eigen::Vector3d perp = v - k * kv, kxv = t * k.cross(v);
    Uni3 r;
    for (int j = 0; j < 3; ++j)
      r[j] = {k[j] * kv + c.v * perp[j] + s.v * kxv[j], c.d1 * perp[j] + s.d1 * kxv[j],
              c.d2 * perp[j] + s.d2 * kxv[j], c.lane};
    return r;
  }
};

// The recursive Newton-Euler algorithm of dynamics::inverseDynamics (rnea.hxx, Featherstone's
// Table 5.1 with gravity as a base acceleration), redone on HD numbers in the 3n variables
// (q, qd, a): lanes q_i -> i, qd_i -> n + i, a_i -> 2n + i. Leaves, per joint, the spatial force
// link i-1 exerts on link i (moment about o_i and force, frame i), as the RNEA's data.force after
// its backward pass, and the joint transforms. Viscous friction (linear in qd, added to tau only)
// is left out: it contributes nothing to second derivatives.
template <int n, int O>
struct HdRnea {
  static constexpr int N = 3 * n;
  std::vector<HRot<N, O>> R;
  std::array<Uni3, n> p;
  std::array<HV3<N, O>, n> fa, fl;  // moment about o_i, force; frame i

  HdRnea(const dynamics::Model& model, const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::VectorXd& a) {
    R.reserve(n);
    HV3<N, O> w_prev{}, v_prev{}, acc_a_prev{}, acc_l_prev{};
    for (int i = 0; i < n; ++i) {
      const dynamics::Link& l = model.links[static_cast<std::size_t>(i)];
      R.emplace_back(l.axis, x(i), i);
      const HRot<N, O>& Ri = R.back();
      const Uni qd{x(n + i), 1.0, 0.0, n + i};
      const Uni qdd{a(i), 1.0, 0.0, 2 * n + i};
      // p = a + R b (a function of q_i alone)
      p[i] = Ri.apply(l.b, false);
      for (int j = 0; j < 3; ++j) p[i][j].v += l.a[j];
      const Eigen::Vector3d s_ang = l.axis, s_lin = l.axis.cross(l.b);
      HV3<N, O> w, v, acc_a, acc_l;
      if (i == 0) {
        const Uni3 g0 = Ri.apply(Eigen::Vector3d(0.0, 0.0, model.gravity), true);
        for (int j = 0; j < 3; ++j) {
          acc_l[j].v = g0[j].v;
          acc_l[j].g[0] = g0[j].d1;
          if constexpr (O == 2) acc_l[j].h[tri<N>(0, 0)] = g0[j].d2;
        }
      } else {
        w = Ri.apply(w_prev, true);
        v = Ri.apply(HV3<N, O>(v_prev + cross(w_prev, p[i])), true);
        acc_a = Ri.apply(acc_a_prev, true);
        acc_l = Ri.apply(HV3<N, O>(acc_l_prev + cross(acc_a_prev, p[i])), true);
        // + w x wJ and w x vJ + v x wJ with wJ = s_ang qd, vJ = s_lin qd
        acc_a = acc_a + scale(qd, cross(w, s_ang));
        acc_l = acc_l + scale(qd, HV3<N, O>(cross(w, s_lin) + cross(v, s_ang)));
      }
      for (int j = 0; j < 3; ++j) {
        // joint velocity: w += s_ang qd, v += s_lin qd; joint acceleration: acc += s qdd
        if (s_ang[j] != 0.0) {
          w[j].v += s_ang[j] * qd.v;
          w[j].g[n + i] += s_ang[j];
          acc_a[j].v += s_ang[j] * qdd.v;
          acc_a[j].g[2 * n + i] += s_ang[j];
        }
        if (s_lin[j] != 0.0) {
          v[j].v += s_lin[j] * qd.v;
          v[j].g[n + i] += s_lin[j];
          acc_l[j].v += s_lin[j] * qdd.v;
          acc_l[j].g[2 * n + i] += s_lin[j];
        }
      }
      const double m = l.mass();
      const Eigen::Vector3d J = l.inertiaDiagonal();
      HV3<N, O> Jw;
      for (int j = 0; j < 3; ++j) Jw[j] = J[j] * w[j];
      const HV3<N, O> wxJw = cross(w, Jw), wxv = cross(w, v);
      for (int j = 0; j < 3; ++j) {
        fa[i][j] = J[j] * acc_a[j] + wxJw[j];
        fl[i][j] = m * (acc_l[j] + wxv[j]);
      }
      w_prev = w;
      v_prev = v;
      acc_a_prev = acc_a;
      acc_l_prev = acc_l;
    }
    for (int i = n - 1; i > 0; --i) {
      // The child's force about the parent's origin, in the parent's frame: [R n + p x (R f); R f].
      const HV3<N, O> Rf = R[i].apply(fl[i], false);
      const HV3<N, O> Rn = R[i].apply(fa[i], false);
      const HV3<N, O> pxRf = cross(Rf, p[i]);  // = -(p x Rf)
      for (int j = 0; j < 3; ++j) {
        fa[i - 1][j] += Rn[j] - pxRf[j];
        fl[i - 1][j] += Rf[j];
      }
    }
  }
};

template <int N>
void unpack_hessian(const HD<N, 2>& g, Eigen::MatrixXd& W) {
  W.resize(N, N);
  int k = 0;
  for (int i = 0; i < N; ++i)
    for (int j = i; j < N; ++j, ++k) W(i, j) = W(j, i) = g.h[k];
}

// W = Hessian of g(q, qd, a) = mu' tau_ID(q, qd, a), exactly (tau_i = S_i' f_i).
template <int n>
void rnea_hessian(const dynamics::Model& model, const Eigen::Ref<const Eigen::VectorXd>& x,
                  const Eigen::VectorXd& a, const Eigen::VectorXd& mu, Eigen::MatrixXd& W) {
  const HdRnea<n, 2> r(model, x, a);
  HD<3 * n, 2> g;
  for (int i = 0; i < n; ++i) {
    const dynamics::Link& l = model.links[static_cast<std::size_t>(i)];
    const Eigen::Vector3d s_ang = l.axis, s_lin = l.axis.cross(l.b);
    for (int j = 0; j < 3; ++j) {
      axpy(g, mu(i) * s_ang[j], r.fa[i][j]);
      axpy(g, mu(i) * s_lin[j], r.fl[i][j]);
    }
  }
  unpack_hessian(g, W);
}

// The rows' values g_r = |y_r|^2 / L_r^2 as order-O numbers in (q, qd, a), y_r the reaction load
// of the row (f_j, or r_j = S_j' (R_j n_P) with n_P the moment about the pin), as
// dynamics::jointReactions computes them from the RNEA's forces.
template <int n, int O>
std::vector<HD<3 * n, O>> load_rows(const dynamics::Model& model, const std::vector<JointLoadConstraint::Row>& rows,
                                    const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::VectorXd& a) {
  constexpr int N = 3 * n;
  const HdRnea<n, O> r(model, x, a);
  std::vector<HD<N, O>> out(rows.size());
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const int j = rows[k].joint;
    const double c = 1.0 / (rows[k].limit * rows[k].limit);
    const dynamics::Link& l = model.links[static_cast<std::size_t>(j)];
    HD<N, O>& g = out[k];
    if (!rows[k].torque) {
      const HV3<N, O> f = r.R[j].apply(r.fl[j], false);
      for (int i = 0; i < 3; ++i) axpy(g, c, HD<N, O>(f[i] * f[i]));
    } else {
      const Eigen::Vector3d pin_in_i = l.pin - l.a - l.b;
      HV3<N, O> nP = r.fa[j];
      const HV3<N, O> pxF = cross(pin_in_i, r.fl[j]);
      for (int i = 0; i < 3; ++i) nP[i] = nP[i] - pxF[i];
      const HV3<N, O> tau = r.R[j].apply(nP, false);
      const Eigen::Matrix<double, 3, 2> S = dynamics::reactionBasis(l.axis);
      for (int col = 0; col < 2; ++col) {
        HD<N, O> rc;
        for (int i = 0; i < 3; ++i) axpy(rc, S(i, col), tau[i]);
        axpy(g, c, HD<N, O>(rc * rc));
      }
    }
  }
  return out;
}

// G(q, qd, a) = sum_rows lambda_r g_r: W = its Hessian in (q, qd, a), dG_da = its gradient in a.
template <int n>
void load_hessian(const dynamics::Model& model, const std::vector<JointLoadConstraint::Row>& rows,
                  const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::VectorXd& a,
                  const Eigen::Ref<const Eigen::VectorXd>& lambda, Eigen::MatrixXd& W, Eigen::VectorXd& dG_da) {
  const auto g = load_rows<n, 2>(model, rows, x, a);
  HD<3 * n, 2> G;
  for (std::size_t k = 0; k < rows.size(); ++k) axpy(G, lambda(static_cast<Eigen::Index>(k)), g[k]);
  unpack_hessian(G, W);
  dG_da.resize(n);
  for (int i = 0; i < n; ++i) dG_da(i) = G.g[2 * n + i];
}

// The rows' gradients in (q, qd, a): Gy (rows x 3n).
template <int n>
void load_gradient(const dynamics::Model& model, const std::vector<JointLoadConstraint::Row>& rows,
                   const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::VectorXd& a, Eigen::MatrixXd& Gy) {
  const auto g = load_rows<n, 1>(model, rows, x, a);
  Gy.resize(static_cast<Eigen::Index>(rows.size()), 3 * n);
  for (std::size_t k = 0; k < rows.size(); ++k)
    for (int i = 0; i < 3 * n; ++i) Gy(static_cast<Eigen::Index>(k), i) = g[k].g[i];
}

// Links for which the exact path is compiled.
constexpr int kExactHessianMaxLinks = 4;

void rnea_hessian_dispatch(const dynamics::Model& model, const Eigen::Ref<const Eigen::VectorXd>& x,
                           const Eigen::VectorXd& a, const Eigen::VectorXd& mu, Eigen::MatrixXd& W) {
  switch (model.nq()) {
    case 1: return rnea_hessian<1>(model, x, a, mu, W);
    case 2: return rnea_hessian<2>(model, x, a, mu, W);
    case 3: return rnea_hessian<3>(model, x, a, mu, W);
    case 4: return rnea_hessian<4>(model, x, a, mu, W);
    default: throw std::logic_error("rnea_hessian: no exact path for this many links");
  }
}

void load_gradient_dispatch(const dynamics::Model& model, const std::vector<JointLoadConstraint::Row>& rows,
                            const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::VectorXd& a, Eigen::MatrixXd& Gy) {
  switch (model.nq()) {
    case 1: return load_gradient<1>(model, rows, x, a, Gy);
    case 2: return load_gradient<2>(model, rows, x, a, Gy);
    case 3: return load_gradient<3>(model, rows, x, a, Gy);
    case 4: return load_gradient<4>(model, rows, x, a, Gy);
    default: throw std::logic_error("load_gradient: no exact path for this many links");
  }
}

void load_hessian_dispatch(const dynamics::Model& model, const std::vector<JointLoadConstraint::Row>& rows,
                           const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::VectorXd& a,
                           const Eigen::Ref<const Eigen::VectorXd>& lambda, Eigen::MatrixXd& W,
                           Eigen::VectorXd& dG_da) {
  switch (model.nq()) {
    case 1: return load_hessian<1>(model, rows, x, a, lambda, W, dG_da);
    case 2: return load_hessian<2>(model, rows, x, a, lambda, W, dG_da);
    case 3: return load_hessian<3>(model, rows, x, a, lambda, W, dG_da);
    case 4: return load_hessian<4>(model, rows, x, a, lambda, W, dG_da);
    default: throw std::logic_error("load_hessian: no exact path for this many links");
  }
}

}  // namespace

// ================================ ArmDynamics ================================

namespace {
constexpr int kHessianLanes = 6;  // (q, qd) of the 3-link arm in one pass
}  // namespace
using HessianJet = ceres::Jet<double, kHessianLanes>;

struct ArmDynamics::Workspace {
  dynamics::Data data;
  dynamics::DataTpl<HessianJet> jet;
  Eigen::Matrix<HessianJet, Eigen::Dynamic, 1> yj, aj;
  Eigen::MatrixXd M, Mp, W, Z;
  Eigen::LLT<Eigen::MatrixXd> llt;
  Eigen::VectorXd a, mu, gp, gm;
  explicit Workspace(const dynamics::Model& m)
      : data(m), jet(m), yj(2 * m.nq()), aj(m.nq()), M(m.nq(), m.nq()), Mp(m.nq(), m.nq()),
        W(Eigen::MatrixXd::Zero(3 * m.nq(), 3 * m.nq())), Z(Eigen::MatrixXd::Zero(3 * m.nq(), 3 * m.nq())),
        llt(m.nq()), a(m.nq()), mu(m.nq()), gp(3 * m.nq()), gm(3 * m.nq()) {}
};

ArmDynamics::ArmDynamics(const dynamics::Model& model, dynamics::DerivativeMethod method)
    : model_(&model), nq_(model.nq()), step_(model, dynamics::StepOptions{method, dynamics::DynamicsPath::Reduced, false}),
      ws_(std::make_unique<Workspace>(model)) {
  const int nx = 2 * nq_;
  xp_ = fp_ = Eigen::VectorXd::Zero(nx);
  Ap_ = Eigen::MatrixXd::Zero(nx, nx);
  Bp_ = Eigen::MatrixXd::Zero(nx, nq_);
}

ArmDynamics::~ArmDynamics() = default;

void ArmDynamics::eval(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef xdot) const {
  ++counters_.eval;
  step_.dynamics(x, u, xdot);
}

void ArmDynamics::jacobian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef xdot,
                           oc::MatrixRef A, oc::MatrixRef B) const {
  ++counters_.jacobian;
  step_.jacobian(x, u, xdot, A, B);
}

void ArmDynamics::hessian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u,
                          const oc::ConstVectorRef& lambda, oc::MatrixRef H) const {
  ++counters_.hessian;
  const int n = nq_, nx = 2 * n;
  H.setZero();
  const auto lq = lambda.tail(n);  // multipliers of the qdd rows; the qd rows of f are linear
  if (lq.cwiseAbs().maxCoeff() == 0.0) return;
  auto& w = *ws_;
  // qdd and its exact first derivatives (the Z of the header's formula).
  step_.jacobian(x, u, fp_, Ap_, Bp_);
  w.a = fp_.tail(n);
  // mu = M(q)^-1 lambda_qdd.
  dynamics::massMatrix(*model_, w.data, x.head(n), w.M);
  w.llt.compute(w.M);
  w.mu = w.llt.solve(lq);
  if (hessian_is_exact()) {
    // W = Hessian of g(q, qd, a) = mu' tau_ID(q, qd, a) in y = (q, qd, a), exactly.
    rnea_hessian_dispatch(*model_, x, w.a, w.mu, w.W);
  } else {
    // The same W by central differences of g's exact gradient in the q and qd coordinates; g is
    // linear in a, so the a-a block is zero.
    w.W.setZero();
    xp_ = x;
    for (int i = 0; i < nx; ++i) {
      const double step = difference_step(x(i));
      xp_(i) = x(i) + step;
      gradient_g(xp_, w.gp);
      xp_(i) = x(i) - step;
      gradient_g(xp_, w.gm);
      const double h2 = (x(i) + step) - (x(i) - step);
      xp_(i) = x(i);
      w.W.col(i) = (w.gp - w.gm) / h2;
    }
    // Symmetrize the (q, qd) block, mirror the a rows into the a columns.
    const Eigen::MatrixXd Wyy = 0.5 * (w.W.topLeftCorner(nx, nx) + w.W.topLeftCorner(nx, nx).transpose());
    w.W.topLeftCorner(nx, nx) = Wyy;
    w.W.topRightCorner(nx, n) = w.W.bottomLeftCorner(n, nx).transpose();
  }
  // Z = d(q, qd, a)/d(x, u): [I 0; qdd_x qdd_u].
  w.Z.setZero();
  w.Z.topLeftCorner(nx, nx).setIdentity();
  w.Z.bottomLeftCorner(n, nx) = Ap_.bottomRows(n);
  w.Z.bottomRightCorner(n, n) = Bp_.bottomRows(n);
  H.noalias() = -(w.Z.transpose() * w.W * w.Z);
  if (!hessian_is_exact()) {
    // The u-x block is d(lambda' qdd_u)/dx = d mu/dx with mu(q) = M(q)^-1 lambda_qdd: differences
    // of mu itself keep their error relative to |mu| (through Z it would be amplified by |M^-1|).
    H.bottomLeftCorner(n, nx).setZero();
    for (int i = 0; i < n; ++i) {
      const double step = difference_step(x(i));
      xp_ = x;
      xp_(i) = x(i) + step;
      dynamics::massMatrix(*model_, w.data, xp_.head(n), w.Mp);
      w.gp.head(n) = w.Mp.llt().solve(lq);
      xp_(i) = x(i) - step;
      dynamics::massMatrix(*model_, w.data, xp_.head(n), w.Mp);
      w.gm.head(n) = w.Mp.llt().solve(lq);
      H.bottomLeftCorner(n, nx).col(i) = (w.gp.head(n) - w.gm.head(n)) / ((x(i) + step) - (x(i) - step));
    }
    H.topRightCorner(nx, n) = H.bottomLeftCorner(n, nx).transpose();
  }
  // Symmetric up to rounding: make it exactly so. Exact structure: qdd is affine in u.
  for (Eigen::Index r = 0; r < H.rows(); ++r)
    for (Eigen::Index c = 0; c < r; ++c) H(r, c) = H(c, r) = 0.5 * (H(r, c) + H(c, r));
  H.bottomRightCorner(n, n).setZero();
}

// grad = d/d(q, qd, a) of mu' tau_ID(q, qd, a) at a = ws_->a, mu = ws_->mu: the (q, qd) part by
// Jets through the RNEA, the a part = M(q) mu.
void ArmDynamics::gradient_g(const Eigen::VectorXd& x, Eigen::VectorXd& grad) const {
  const int n = nq_, nx = 2 * n;
  auto& w = *ws_;
  for (int c0 = 0; c0 < nx; c0 += kHessianLanes) {
    const int lanes = std::min(kHessianLanes, nx - c0);
    for (int k = 0; k < nx; ++k) {
      HessianJet v(x(k));
      const int l = k - c0;
      if (l >= 0 && l < lanes) v.v[l] = 1.0;
      w.yj[k] = v;
    }
    for (int k = 0; k < n; ++k) w.aj[k] = HessianJet(w.a(k));
    dynamics::inverseDynamics(*model_, w.jet, w.yj.head(n), w.yj.tail(n), w.aj);
    for (int l = 0; l < lanes; ++l) {
      double s = 0.0;
      for (int r = 0; r < n; ++r) s += w.mu(r) * w.jet.tau[r].v[l];
      grad(c0 + l) = s;
    }
  }
  dynamics::massMatrix(*model_, w.data, x.head(n), w.Mp);
  grad.tail(n).noalias() = w.Mp * w.mu;
}

bool ArmDynamics::hessian_is_exact() const { return nq_ <= kExactHessianMaxLinks && !force_difference_hessian_; }

oc::BoolMatrix ArmDynamics::jacobian_pattern() const {
  const int n = nq_, nx = 2 * n;
  oc::BoolMatrix p = oc::BoolMatrix::Constant(nx, nx + n, false);
  for (int i = 0; i < n; ++i) p(i, n + i) = true;
  p.bottomRows(n).setConstant(true);
  return p;
}

// ============================ JointLoadConstraint ============================

namespace {
constexpr int kLoadLanes = 9;  // one Jet pass for the 3-link arm's (q, qd, u)
using LoadJet = ceres::Jet<double, kLoadLanes>;
}  // namespace

struct JointLoadConstraint::Workspace {
  dynamics::Data data;
  dynamics::DataTpl<LoadJet> jet;
  Eigen::Matrix<LoadJet, Eigen::Dynamic, 1> q, qd, u;
  // Second derivatives: qdd and its derivatives, and its Hessian, through the arm's dynamics.
  ArmDynamics dynamics;
  Eigen::VectorXd xdot, a, dG_da, lambda_dyn;
  Eigen::MatrixXd A, B, W, Z, Hq, Gy;
  explicit Workspace(const dynamics::Model& m)
      : data(m), jet(m), q(m.nq()), qd(m.nq()), u(m.nq()), dynamics(m), xdot(2 * m.nq()), a(m.nq()),
        dG_da(m.nq()), lambda_dyn(Eigen::VectorXd::Zero(2 * m.nq())), A(2 * m.nq(), 2 * m.nq()),
        B(2 * m.nq(), m.nq()), Z(Eigen::MatrixXd::Zero(3 * m.nq(), 3 * m.nq())), Hq(3 * m.nq(), 3 * m.nq()) {}
};

bool JointLoadConstraint::hessian_is_exact() const { return model_->nq() <= kExactHessianMaxLinks; }

void JointLoadConstraint::hessian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u,
                                  const oc::ConstVectorRef& lambda, oc::MatrixRef H) const {
  if (!hessian_is_exact()) {
    oc::PathConstraint::hessian(x, u, lambda, H);  // central differences of the exact Jacobian
    return;
  }
  const int n = model_->nq(), nx = 2 * n;
  auto& w = *ws_;
  // g(z) = G(q, qd, qdd(z)):  H = Z' W Z + sum_k dG/da_k d2 qdd_k/dz2, Z = d(q, qd, a)/d(x, u).
  w.dynamics.jacobian(x, u, w.xdot, w.A, w.B);
  w.a = w.xdot.tail(n);
  load_hessian_dispatch(*model_, rows_, x, w.a, lambda, w.W, w.dG_da);
  w.Z.setZero();
  w.Z.topLeftCorner(nx, nx).setIdentity();
  w.Z.bottomLeftCorner(n, nx) = w.A.bottomRows(n);
  w.Z.bottomRightCorner(n, n) = w.B.bottomRows(n);
  H.noalias() = w.Z.transpose() * w.W * w.Z;
  w.lambda_dyn.tail(n) = w.dG_da;
  w.dynamics.hessian(x, u, w.lambda_dyn, w.Hq);
  H += w.Hq;
  for (Eigen::Index r = 0; r < H.rows(); ++r)
    for (Eigen::Index c = 0; c < r; ++c) H(r, c) = H(c, r) = 0.5 * (H(r, c) + H(c, r));
}

JointLoadConstraint::JointLoadConstraint(const dynamics::Model& model, const Eigen::VectorXd& force_limit,
                                         const Eigen::VectorXd& torque_limit)
    : model_(&model) {
  const int n = model.nq();
  if (force_limit.size() != n || torque_limit.size() != n)
    throw std::invalid_argument("JointLoadConstraint: one force and one torque limit per joint (+inf = none)");
  for (int i = 0; i < n; ++i) {
    if (!(force_limit(i) > 0.0) || !(torque_limit(i) > 0.0))
      throw std::invalid_argument("JointLoadConstraint: limits must be positive (joint " + std::to_string(i + 1) + ")");
    if (std::isfinite(force_limit(i))) rows_.push_back({i, false, force_limit(i)});
  }
  for (int i = 0; i < n; ++i)
    if (std::isfinite(torque_limit(i))) rows_.push_back({i, true, torque_limit(i)});
  ws_ = std::make_unique<Workspace>(model);
}

JointLoadConstraint::~JointLoadConstraint() = default;

void JointLoadConstraint::bounds(oc::VectorRef lower, oc::VectorRef upper) const {
  lower.setConstant(-kInf);
  upper.setOnes();
}

void JointLoadConstraint::eval(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef g) const {
  const int n = model_->nq();
  auto& d = ws_->data;
  dynamics::constraintDynamics(*model_, d, x.head(n), x.tail(n), u);
  for (std::size_t r = 0; r < rows_.size(); ++r) {
    const Row& row = rows_[r];
    const double v = row.torque ? d.r[static_cast<std::size_t>(row.joint)].squaredNorm()
                                : d.f[static_cast<std::size_t>(row.joint)].squaredNorm();
    g(static_cast<Eigen::Index>(r)) = v / (row.limit * row.limit);
  }
}

void JointLoadConstraint::jacobian(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u, oc::VectorRef g,
                                   oc::MatrixRef Gx, oc::MatrixRef Gu) const {
  const int n = model_->nq(), nx = 2 * n, nz = 3 * n;
  auto& w = *ws_;
  if (n <= kExactHessianMaxLinks) {
    // The values from constraintDynamics; the derivatives through the RNEA route (the same loads
    // at a = qdd): dg/dz = dG/dy E + dG/da qdd_z, first-order forward differentiation.
    eval(x, u, g);
    w.dynamics.jacobian(x, u, w.xdot, w.A, w.B);
    w.a = w.xdot.tail(n);
    load_gradient_dispatch(*model_, rows_, x, w.a, w.Gy);
    const auto Ga = w.Gy.rightCols(n);
    Gx = w.Gy.leftCols(nx);
    Gx.noalias() += Ga * w.A.bottomRows(n);
    Gu.noalias() = Ga * w.B.bottomRows(n);
    return;
  }
  for (int c0 = 0; c0 < nz; c0 += kLoadLanes) {
    const int lanes = std::min(kLoadLanes, nz - c0);
    auto seed = [&](int index, double value) {
      LoadJet v(value);
      const int l = index - c0;
      if (l >= 0 && l < lanes) v.v[l] = 1.0;
      return v;
    };
    for (int k = 0; k < n; ++k) {
      w.q[k] = seed(k, x(k));
      w.qd[k] = seed(n + k, x(n + k));
      w.u[k] = seed(nx + k, u(k));
    }
    dynamics::constraintDynamics(*model_, w.jet, w.q, w.qd, w.u);
    for (std::size_t r = 0; r < rows_.size(); ++r) {
      const Row& row = rows_[r];
      const std::size_t j = static_cast<std::size_t>(row.joint);
      LoadJet v(0.0);
      if (row.torque)
        for (int c = 0; c < 2; ++c) v += w.jet.r[j][c] * w.jet.r[j][c];
      else
        for (int c = 0; c < 3; ++c) v += w.jet.f[j][c] * w.jet.f[j][c];
      v *= 1.0 / (row.limit * row.limit);
      const auto ri = static_cast<Eigen::Index>(r);
      g(ri) = v.a;
      for (int l = 0; l < lanes; ++l) {
        const int col = c0 + l;
        if (col < nx)
          Gx(ri, col) = v.v[l];
        else
          Gu(ri, col - nx) = v.v[l];
      }
    }
  }
}

void JointLoadConstraint::loadNorms(const oc::ConstVectorRef& x, const oc::ConstVectorRef& u,
                                    Eigen::VectorXd& force, Eigen::VectorXd& torque) const {
  const int n = model_->nq();
  auto& d = ws_->data;
  dynamics::constraintDynamics(*model_, d, x.head(n), x.tail(n), u);
  force.resize(n);
  torque.resize(n);
  for (int i = 0; i < n; ++i) {
    force(i) = d.f[static_cast<std::size_t>(i)].norm();
    torque(i) = d.r[static_cast<std::size_t>(i)].norm();
  }
}

// ============================== local error ==============================

namespace {

dynamics::Dopri5Options error_integrator_options(double rtol) {
  if (!(rtol > 0.0) || rtol > 1e-10)
    throw std::invalid_argument("local error: rtol must be in (0, 1e-10], got " + std::to_string(rtol));
  dynamics::Dopri5Options o;
  o.rtol = rtol;
  o.atol = rtol * 1e-2;
  return o;
}

// Integrates interval k from x (in place) under the transcription's control interpolant.
void integrate_interval(const oc::Transcription& tr, const Eigen::VectorXd& z, const Eigen::VectorXd& times, int k,
                        dynamics::Dopri5& integrator, Eigen::VectorXd& x, Eigen::VectorXd& u) {
  const double t0 = times(tr.knot_node(k)), t1 = times(tr.knot_node(k + 1));
  const double h = t1 - t0;
  const auto& f = tr.dynamics();
  auto rhs = [&](double t, const Eigen::VectorXd& xx, Eigen::VectorXd& xdot) {
    tr.control(z, k, (t - t0) / h, u);
    f.eval(xx, u, xdot);
  };
  integrator.integrate(rhs, t0, t1, x);
}

}  // namespace

LocalError localError(const oc::Transcription& tr, const Eigen::VectorXd& z, double rtol) {
  dynamics::Dopri5 integrator(tr.nx(), error_integrator_options(rtol));
  const Eigen::VectorXd times = tr.node_times(z);
  LocalError e;
  e.per_interval.resize(tr.intervals());
  Eigen::VectorXd x(tr.nx()), u(tr.nu());
  for (int k = 0; k < tr.intervals(); ++k) {
    x = z.segment(tr.state_index(tr.knot_node(k)), tr.nx());
    double err;
    try {
      integrate_interval(tr, z, times, k, integrator, x, u);
      err = (x - z.segment(tr.state_index(tr.knot_node(k + 1)), tr.nx())).cwiseAbs().maxCoeff();
      if (!std::isfinite(err)) err = kInf;
    } catch (const dynamics::IntegrationError&) {
      err = kInf;
    }
    e.per_interval(k) = err;
    e.max = std::max(e.max, err);
  }
  return e;
}

double resimulationError(const oc::Transcription& tr, const Eigen::VectorXd& z, double rtol) {
  dynamics::Dopri5 integrator(tr.nx(), error_integrator_options(rtol));
  const Eigen::VectorXd times = tr.node_times(z);
  Eigen::VectorXd x = z.segment(tr.state_index(0), tr.nx()), u(tr.nu());
  try {
    for (int k = 0; k < tr.intervals(); ++k) integrate_interval(tr, z, times, k, integrator, x, u);
  } catch (const dynamics::IntegrationError&) {
    return kInf;
  }
  const double err = (x - z.segment(tr.state_index(tr.nodes() - 1), tr.nx())).cwiseAbs().maxCoeff();
  return std::isfinite(err) ? err : kInf;
}

PeakLoads replayedPeakLoads(const oc::Transcription& tr, const Eigen::VectorXd& z, const JointLoadConstraint& probe,
                            int samples_per_interval, double rtol) {
  if (samples_per_interval < 1) throw std::invalid_argument("replayedPeakLoads: samples_per_interval must be >= 1");
  const int n = tr.nu();
  PeakLoads peak{Eigen::VectorXd::Zero(n), Eigen::VectorXd::Zero(n)};
  dynamics::Dopri5 integrator(tr.nx(), error_integrator_options(rtol));
  const Eigen::VectorXd times = tr.node_times(z);
  const auto& f = tr.dynamics();
  Eigen::VectorXd x(tr.nx()), u(tr.nu()), us(tr.nu()), fn(n), rn(n);
  std::vector<double> outputs(static_cast<std::size_t>(samples_per_interval) + 1);
  for (int k = 0; k < tr.intervals(); ++k) {
    const double t0 = times(tr.knot_node(k)), t1 = times(tr.knot_node(k + 1)), h = t1 - t0;
    for (int s = 0; s <= samples_per_interval; ++s)
      outputs[static_cast<std::size_t>(s)] = s == samples_per_interval ? t1 : t0 + h * s / samples_per_interval;
    x = z.segment(tr.state_index(tr.knot_node(k)), tr.nx());
    auto rhs = [&](double t, const Eigen::VectorXd& xx, Eigen::VectorXd& xdot) {
      tr.control(z, k, (t - t0) / h, u);
      f.eval(xx, u, xdot);
    };
    auto observe = [&](double t, const Eigen::VectorXd& xt) {
      tr.control(z, k, (t - t0) / h, us);  // its own buffer: rhs's u may be mid-step
      probe.loadNorms(xt, us, fn, rn);
      peak.force = peak.force.cwiseMax(fn);
      peak.torque = peak.torque.cwiseMax(rn);
    };
    try {
      integrator.integrate(rhs, t0, t1, x, std::span<const double>(outputs), observe);
    } catch (const dynamics::IntegrationError&) {
      peak.force.setConstant(kInf);
      peak.torque.setConstant(kInf);
      return peak;
    }
  }
  // A non-finite state gives NaN norms, which cwiseMax may drop: say so as +inf.
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(peak.force(i))) peak.force(i) = kInf;
    if (!std::isfinite(peak.torque(i))) peak.torque(i) = kInf;
  }
  return peak;
}

// ============================== trajectory files ==============================

void writeTrajectory(const std::string& path, const oc::Trajectory& tr, int n) {
  const Eigen::Index K = tr.t.size();
  if (tr.x.rows() != 2 * n || tr.u.rows() != n || tr.x.cols() != K || tr.u.cols() != K)
    throw std::invalid_argument("writeTrajectory: sizes do not match " + std::to_string(n) + " joints");
  std::vector<std::string> names{"t"};
  for (const char* prefix : {"q", "qd", "u"})
    for (int i = 1; i <= n; ++i) names.push_back(prefix + std::to_string(i));
  names.push_back("node");
  Eigen::MatrixXd v(K, 3 * n + 2);
  v.col(0) = tr.t;
  v.middleCols(1, 2 * n) = tr.x.transpose();
  v.middleCols(1 + 2 * n, n) = tr.u.transpose();
  for (Eigen::Index j = 0; j < K; ++j)
    v(j, 3 * n + 1) = j < static_cast<Eigen::Index>(tr.node.size()) ? tr.node[static_cast<std::size_t>(j)] : 0;
  dynamics::writeCsv(path, names, v);
}

oc::Trajectory readTrajectory(const std::string& path, int n) {
  const dynamics::Table table = dynamics::readCsv(path);
  dynamics::requireIncreasing(table, "t");
  oc::Trajectory tr;
  tr.t = table.column("t");
  tr.x.resize(2 * n, table.rows());
  tr.x.topRows(n) = table.columns("q", n).transpose();
  tr.x.bottomRows(n) = table.columns("qd", n).transpose();
  tr.u = table.columns("u", n).transpose();
  if (table.has("node")) {
    const Eigen::VectorXd node = table.column("node");
    for (Eigen::Index j = 0; j < node.size(); ++j) tr.node.push_back(node(j) != 0.0 ? 1 : 0);
  }
  return tr;
}

// ================================ saved multipliers ================================

std::string dualsPathFor(const std::string& trajectory_path) {
  std::filesystem::path p(trajectory_path);
  if (p.extension() == ".csv") p.replace_extension();
  return p.string() + ".duals.json";
}

void writeDuals(const std::string& path, const std::string& method, const std::vector<double>& mesh,
                const oc::Result& r) {
  using json = nlohmann::json;
  const Eigen::Index n = r.z.size();
  if (r.lambda.size() != r.constraints || r.z_lower.size() != n || r.z_upper.size() != n)
    throw std::invalid_argument("writeDuals: the result has no multipliers (only Ipopt gives them)");
  json j;
  j["format"] = "armopt duals 1";
  j["method"] = method;
  j["intervals"] = mesh.size();
  j["mesh"] = mesh;
  j["duration"] = r.duration;
  j["variables"] = r.variables;
  j["constraints"] = r.constraints;
  j["success"] = r.success;
  j["status"] = r.status;
  j["barrier"] = jsonNumber(r.barrier);
  j["z"] = jsonArray(r.z);
  j["lambda"] = jsonArray(r.lambda);
  j["z_lower"] = jsonArray(r.z_lower);
  j["z_upper"] = jsonArray(r.z_upper);
  // nlohmann writes the shortest representation that reads back to the same double.
  dynamics::writeFileAtomically(path, j.dump() + "\n");
}

SavedDuals readDuals(const std::string& path) {
  using json = nlohmann::json;
  std::ifstream in(path);
  if (!in) throw std::invalid_argument("cannot open duals file " + path);
  const std::string hint = " (delete it to warm start from the trajectory's primal values only)";
  json j;
  try {
    j = json::parse(in);
  } catch (const json::parse_error& e) {
    throw std::invalid_argument(path + ": not valid JSON: " + e.what() + hint);
  }
  auto fail = [&](const std::string& key, const std::string& what) {
    throw std::invalid_argument(path + ": " + key + ": " + what + hint);
  };
  if (!j.is_object()) fail("(top level)", "expected an object");
  auto need = [&](const char* key) -> const json& {
    if (!j.contains(key)) fail(key, "missing");
    return j[key];
  };
  auto vector = [&](const char* key, Eigen::Index size) {
    const json& a = need(key);
    if (!a.is_array() || static_cast<Eigen::Index>(a.size()) != size)
      fail(key, "expected a list of " + std::to_string(size) + " numbers");
    Eigen::VectorXd v(size);
    for (Eigen::Index i = 0; i < size; ++i) {
      const json& e = a[static_cast<std::size_t>(i)];
      if (!e.is_number() || !std::isfinite(e.get<double>())) fail(key, "entry " + std::to_string(i) + " is not a finite number");
      v(i) = e.get<double>();
    }
    return v;
  };
  auto integer = [&](const char* key) {
    const json& e = need(key);
    if (!e.is_number_integer() || e.get<long>() < 0) fail(key, "expected a non-negative integer");
    return static_cast<int>(e.get<long>());
  };
  if (need("format") != "armopt duals 1") fail("format", "expected \"armopt duals 1\"");
  SavedDuals s;
  s.source = path;
  if (!need("method").is_string()) fail("method", "expected a string");
  s.method = j["method"].get<std::string>();
  s.variables = integer("variables");
  s.constraints = integer("constraints");
  if (!need("success").is_boolean()) fail("success", "expected true or false");
  s.success = j["success"].get<bool>();
  const json& mesh = need("mesh");
  if (!mesh.is_array() || mesh.empty()) fail("mesh", "expected a non-empty list of interval fractions");
  for (const json& e : mesh) {
    if (!e.is_number() || !(e.get<double>() > 0.0)) fail("mesh", "interval fractions must be positive numbers");
    s.mesh.push_back(e.get<double>());
  }
  s.z = vector("z", s.variables);
  s.duals.lambda = vector("lambda", s.constraints);
  s.duals.z_lower = vector("z_lower", s.variables);
  s.duals.z_upper = vector("z_upper", s.variables);
  if ((s.duals.z_lower.array() < 0.0).any() || (s.duals.z_upper.array() < 0.0).any())
    fail("z_lower", "bound multipliers must be >= 0");
  const json& mu = need("barrier");
  if (mu.is_number()) s.duals.barrier = mu.get<double>();
  else if (!mu.is_null()) fail("barrier", "expected a number or null");
  return s;
}

// ================================ the driver ================================

// Cold-start settings: Ipopt's defaults (monotone barrier, mu_init 0.1) with optimal_control's
// "defects" scaling and the exact Hessian. Measured on this machine (SU-1 = swing_up.json,
// Hermite-Simpson N = 100; times with the machine quiet):
// - scaling: "defects" 180 iterations, 1.9-2.6 s; Ipopt's gradient-based scaling (CasADi's
//   default) 217 iterations, as CasADi reports, and about 20% slower;
// - mu_strategy adaptive: 123 iterations but no faster (each iteration costs more), and in warm
//   starts it changed the local optimum reached (below), so it is not the default;
// - hessian limited-memory: 237 iterations and slower than the exact Hessian (whose evaluation is
//   cheap: ~18 us per node, see ArmDynamics::hessian);
// - MUMPS pivot order, scaling and pivot tolerance: no difference beyond the timing noise.
// Profile of SU-1 (print_timing_statistics): Ipopt's own work 0.96 s (mostly MUMPS), Hessian
// 0.65 s, constraint Jacobian 0.22 s, constraints 0.03 s.
oc::IpoptOptions ipoptOptionsFor(const ArmProblem& problem, WarmStart warm, const OptimizeOptions& options) {
  oc::IpoptOptions o;
  o.tol = problem.solver.tol.value_or(1e-8);
  o.max_iter = problem.solver.max_iter.value_or(3000);
  o.hessian = problem.solver.hessian;
  o.print_level = options.print_level;
  o.scaling = "defects";
  // MUMPS's own row/column scaling (Ipopt's mumps_scaling 77, automatic) is recomputed at every
  // factorization and buys nothing here: the NLP is already scaled (defects per unit time). Off:
  // the same iterates and costs (SU-1, MT-1, light-base, heavy-tip and trapezoidal variants:
  // equal iteration counts to +-2), and CPU time of MT-1 HS50 0.24 -> 0.17 s, SU-1 -7 %.
  o.integer_options["mumps_scaling"] = 0;
  if (warm == WarmStart::on_mesh) {
    // A point of this NLP without its multipliers (a file on the same mesh, e.g. written with
    // --no-duals or by NLopt): treated as its optimum. The closest primal-only equivalent of
    // Ipopt's warm_start_init_point (which needs multipliers): least-squares constraint
    // multipliers (Ipopt's default), bound multipliers mu / slack (mu-based) at a barrier of
    // the size a tol = 1e-8 solve ends with, and bound pushes that leave active bounds active.
    // From SU-1's and MT-1's own optima: 5 and 4 iterations (12 and 11 with the interpolated
    // preset below), same cost to 1e-12; but from another mesh's optimum this preset is worse
    // (SU-1 N = 100 from N = 50: 268 iterations instead of 113), hence the distinction.
    o.numeric_options["mu_init"] = 1e-8;
    o.string_options["bound_mult_init_method"] = "mu-based";
    o.numeric_options["bound_push"] = 1e-9;
    o.numeric_options["bound_frac"] = 1e-9;
  } else if (warm == WarmStart::interpolated) {
    // A refinement pass starts from the previous optimum interpolated onto the finer mesh
    // (primal only: the coarser mesh's multipliers do not fit). Ipopt's cold defaults (mu_init 0.1,
    // bound_push 0.01) would first push that point away from its active bounds; a barrier of
    // 1e-3 and bound push of 1e-6 keep it. Measured on SU-1 refined from 25 intervals to 1e-4:
    // 140 iterations for the first pass instead of 215 (mu_init 1e-5, the iterate is not yet
    // close enough for so small a barrier) or 125-130 with more iterations later (0.1 / 1e-2).
    // mu_strategy adaptive was faster but left the second pass in a worse local optimum
    // (136.73 instead of 136.08), so the monotone default stays.
    o.numeric_options["mu_init"] = 1e-3;
    o.numeric_options["bound_push"] = 1e-6;
    o.numeric_options["bound_frac"] = 1e-6;
  }
  for (const auto& [k, v] : options.ipopt_options) {
    // Integers, then reals, then strings: Ipopt refuses an option given with the wrong type.
    char* end = nullptr;
    const long iv = std::strtol(v.c_str(), &end, 10);
    if (end && *end == '\0' && !v.empty()) {
      o.integer_options[k] = static_cast<int>(iv);
      continue;
    }
    const double dv = std::strtod(v.c_str(), &end);
    if (end && *end == '\0' && !v.empty()) {
      o.numeric_options[k] = dv;
      continue;
    }
    o.string_options[k] = v;
  }
  return o;
}

namespace {

// Everything a transcription refers to, kept alive together.
struct Context {
  ArmProblem problem;
  std::unique_ptr<ArmDynamics> dynamics;
  std::unique_ptr<JointLoadConstraint> loads;

  explicit Context(const ArmProblem& p) : problem(p) {
    dynamics = std::make_unique<ArmDynamics>(problem.model);
    if (problem.has_load_limits())
      loads = std::make_unique<JointLoadConstraint>(problem.model, problem.joint_force_limit, problem.joint_torque_limit);
  }

  std::unique_ptr<oc::Transcription> transcription(const oc::Mesh& mesh) const {
    if (problem.transcription.method == "trapezoidal")
      return std::make_unique<oc::TrapezoidalCollocation>(*dynamics, problem.problem, mesh, loads.get());
    return std::make_unique<oc::HermiteSimpsonCollocation>(*dynamics, problem.problem, mesh, loads.get());
  }
};

// duals: a primal-dual warm start (Ipopt's warm_start_init_point; solve_ipopt then sets the
// barrier and bound pushes itself, so the primal-only warm preset is not applied on top).
oc::Result solve(const Context& c, const oc::Transcription& tr, const Eigen::VectorXd& z0, WarmStart warm,
                 const OptimizeOptions& options, const oc::Duals* duals = nullptr) {
  const SolverSettings& s = c.problem.solver;
  if (s.name == "nlopt") {
    oc::NloptOptions o;
    o.algorithm = s.algorithm;
    if (s.tol) o.ftol_rel = *s.tol;
    if (s.max_iter) o.max_eval = *s.max_iter;
    return oc::solve_nlopt(tr, z0, o);
  }
  if (duals) return oc::solve_ipopt(tr, z0, *duals, ipoptOptionsFor(c.problem, WarmStart::cold, options));
  return oc::solve_ipopt(tr, z0, ipoptOptionsFor(c.problem, warm, options));
}

// Why saved multipliers cannot start tr at z0 (the guess on tr's mesh); empty when they can.
std::string duals_mismatch(const SavedDuals& s, const ArmProblem& p, const oc::Transcription& tr,
                           const Eigen::VectorXd& z0) {
  if (p.solver.name != "ipopt") return "solver " + p.solver.name + " takes no multipliers";
  if (!s.success) return "the saved solve did not succeed";
  if (s.method != tr.name()) return "saved for " + s.method + ", this is " + tr.name();
  if (static_cast<int>(s.mesh.size()) != tr.intervals())
    return "saved on " + std::to_string(s.mesh.size()) + " intervals, this mesh has " + std::to_string(tr.intervals());
  for (std::size_t k = 0; k < s.mesh.size(); ++k)
    if (std::abs(s.mesh[k] - tr.mesh().fractions[k]) > 1e-12) return "saved on another mesh of as many intervals";
  if (s.variables != tr.num_variables() || s.constraints != tr.num_constraints())
    return "saved for " + std::to_string(s.variables) + " variables and " + std::to_string(s.constraints) +
           " constraints, this NLP has " + std::to_string(tr.num_variables()) + " and " +
           std::to_string(tr.num_constraints());
  // The CSV's values (clamped to the bounds, which Ipopt may overstep by its bound relaxation
  // of 1e-8 relative) must be the saved point: otherwise the sidecar is another solve's.
  const double scale = 1.0 + s.z.cwiseAbs().maxCoeff();
  if ((z0 - s.z).cwiseAbs().maxCoeff() > 1e-6 * scale)
    return "the trajectory's values differ from the saved point (the duals file belongs to another solve)";
  return {};
}

// A guess trajectory sampled at K points over [0, T] with q(s) = q0 + dq shape(s) per joint,
// qd its time derivative, u = 0. Free final entries: dq = 0.
oc::Trajectory shaped_guess(const oc::Problem& p, int n, double T, const std::function<double(double)>& shape,
                            const std::function<double(double)>& dshape, const Eigen::MatrixXd& extra = {}) {
  const int K = 201;
  oc::Trajectory g;
  g.t = Eigen::VectorXd::LinSpaced(K, 0.0, T);
  g.x.resize(2 * n, K);
  g.u = Eigen::MatrixXd::Zero(n, K);
  Eigen::VectorXd dq(n);
  for (int i = 0; i < n; ++i) dq(i) = std::isnan(p.final_state(i)) ? 0.0 : p.final_state(i) - p.initial_state(i);
  for (int k = 0; k < K; ++k) {
    const double s = static_cast<double>(k) / (K - 1);
    for (int i = 0; i < n; ++i) {
      double q = p.initial_state(i) + dq(i) * shape(s), qd = dq(i) * dshape(s) / T;
      // extra: rows (joint, amplitude, frequency m) of a + a sin(m pi s) perturbation
      for (Eigen::Index r = 0; r < extra.rows(); ++r)
        if (static_cast<int>(extra(r, 0)) == i) {
          const double a = extra(r, 1), m = extra(r, 2);
          q += a * std::sin(m * std::numbers::pi * s);
          qd += a * m * std::numbers::pi * std::cos(m * std::numbers::pi * s) / T;
        }
      g.x(i, k) = q;
      g.x(n + i, k) = qd;
    }
  }
  return g;
}

struct Start {
  std::string description;
  Eigen::VectorXd z0;
  WarmStart warm = WarmStart::cold;  // a given trajectory (likely an earlier optimum): warm settings
  const oc::Duals* duals = nullptr;  // its multipliers, when they fit: primal-dual warm start
};

// A given trajectory whose samples are exactly this transcription's nodes (times and knot /
// midpoint marks) is a point of this NLP; otherwise it is interpolated.
WarmStart warm_kind(const oc::Transcription& tr, const oc::Trajectory& g) {
  if (g.t.size() != tr.nodes()) return WarmStart::interpolated;
  Eigen::VectorXd w = Eigen::VectorXd::Zero(tr.num_variables());
  if (tr.free_time()) w(tr.time_index()) = g.t(g.t.size() - 1);
  const Eigen::VectorXd t = tr.node_times(w);
  for (int j = 0; j < tr.nodes(); ++j) {
    if (std::abs(t(j) - g.t(j)) > 1e-12 * (1.0 + std::abs(t(j)))) return WarmStart::interpolated;
    const int mark = j % tr.nodes_per_interval() == 0 ? 0 : 1;
    if (!g.node.empty() && g.node[static_cast<std::size_t>(j)] != mark) return WarmStart::interpolated;
  }
  return WarmStart::on_mesh;
}

std::vector<Start> make_starts(const Context& c, const oc::Transcription& tr, const OptimizeOptions& options,
                               const oc::Trajectory* file_guess) {
  const ArmProblem& ap = c.problem;
  const oc::Problem& p = ap.problem;
  const int n = ap.joints();
  std::vector<Start> starts;
  if (options.guess) {
    starts.push_back({"given trajectory", tr.initial_guess(*options.guess), warm_kind(tr, *options.guess)});
  } else if (file_guess) {
    starts.push_back({"file " + ap.initial_guess.file, tr.initial_guess(*file_guess), warm_kind(tr, *file_guess)});
  } else {
    starts.push_back({"linear", tr.initial_guess()});
  }
  const double T = p.free_time ? 0.5 * (p.free_time->min + p.free_time->max) : p.duration;
  const double pi = std::numbers::pi;
  std::mt19937 rng(options.seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  for (int k = 1; k < options.starts; ++k) {
    oc::Trajectory g;
    std::string what;
    if (k == 1) {
      // Swing back first: s - 0.5 sin(pi s) starts backwards (slope 1 - pi/2 < 0), then goes through.
      g = shaped_guess(p, n, T, [&](double s) { return s - 0.5 * std::sin(pi * s); },
                       [&](double s) { return 1.0 - 0.5 * pi * std::cos(pi * s); });
      what = "swing back first";
    } else if (k == 2) {
      // Back, forward past the goal, back: s - 0.3 sin(2 pi s).
      g = shaped_guess(p, n, T, [&](double s) { return s - 0.3 * std::sin(2 * pi * s); },
                       [&](double s) { return 1.0 - 0.6 * pi * std::cos(2 * pi * s); });
      what = "swing back and forth";
    } else {
      // Linear plus random sine bumps on every joint (amplitude up to 0.5 rad, 1 to 3 half-waves).
      Eigen::MatrixXd extra(n, 3);
      for (int i = 0; i < n; ++i) {
        extra(i, 0) = i;
        extra(i, 1) = 0.5 * uniform(rng);
        extra(i, 2) = 1 + static_cast<int>(std::floor(1.5 * (uniform(rng) + 1.0)) ) % 3;
      }
      g = shaped_guess(p, n, T, [](double s) { return s; }, [](double) { return 1.0; }, extra);
      what = "perturbed linear (seed " + std::to_string(options.seed) + ", draw " + std::to_string(k - 2) + ")";
    }
    starts.push_back({what, tr.initial_guess(g), WarmStart::cold});
  }
  return starts;
}

// The previous solution on a new mesh: states by the cubic Hermite interpolant of each old
// interval (x_k, x_k+1 and slopes f_k, f_k+1; for Hermite-Simpson it is the collocation cubic),
// controls by the old transcription's own interpolant; T and the peak variable carried over.
Eigen::VectorXd interpolate_solution(const oc::Transcription& from, const Eigen::VectorXd& z,
                                     const oc::Transcription& to) {
  const int nx = from.nx(), nu = from.nu(), K = from.intervals();
  const Eigen::VectorXd t_old = from.node_times(z);
  Eigen::VectorXd knots(K + 1);
  for (int k = 0; k <= K; ++k) knots(k) = t_old(from.knot_node(k));
  Eigen::MatrixXd f(nx, K + 1);
  for (int k = 0; k <= K; ++k) {
    Eigen::VectorXd fk(nx);
    from.dynamics().eval(z.segment(from.state_index(from.knot_node(k)), nx),
                         z.segment(from.control_index(from.knot_node(k)), nu), fk);
    f.col(k) = fk;
  }
  Eigen::VectorXd w = Eigen::VectorXd::Zero(to.num_variables());
  if (to.free_time()) w(to.time_index()) = from.final_time(z);
  if (to.has_peak()) w(to.peak_index()) = from.has_peak() ? z(from.peak_index()) : 0.0;
  const Eigen::VectorXd t_new = to.node_times(w);
  Eigen::VectorXd u(nu);
  for (int j = 0; j < to.nodes(); ++j) {
    const double t = t_new(j);
    int k = static_cast<int>(std::upper_bound(knots.data(), knots.data() + K + 1, t) - knots.data()) - 1;
    k = std::clamp(k, 0, K - 1);
    const double h = knots(k + 1) - knots(k);
    const double s = std::clamp((t - knots(k)) / h, 0.0, 1.0);
    const double s2 = s * s, s3 = s2 * s;
    const auto x0 = z.segment(from.state_index(from.knot_node(k)), nx);
    const auto x1 = z.segment(from.state_index(from.knot_node(k + 1)), nx);
    w.segment(to.state_index(j), nx) = (2 * s3 - 3 * s2 + 1) * x0 + (s3 - 2 * s2 + s) * h * f.col(k) +
                                       (-2 * s3 + 3 * s2) * x1 + (s3 - s2) * h * f.col(k + 1);
    from.control(z, k, s, u);
    w.segment(to.control_index(j), nu) = u;
  }
  Eigen::VectorXd lo(to.num_variables()), hi(to.num_variables());
  to.variable_bounds(lo, hi);
  return w.cwiseMax(lo).cwiseMin(hi);
}

// Splits every interval whose local error exceeds tol into 2 or 3 equal parts: the local error
// of a scheme of order p scales as h^(p+1), so halving divides it by 2^(p+1) (32 for
// Hermite-Simpson, 8 for trapezoidal); three parts when halving would not be enough.
std::vector<double> refine_mesh(const std::vector<double>& fractions, const Eigen::VectorXd& errors, double tol,
                                int order) {
  std::vector<double> out;
  for (std::size_t k = 0; k < fractions.size(); ++k) {
    const double e = errors(static_cast<Eigen::Index>(k));
    int parts = 1;
    if (!(e <= tol)) parts = (std::isfinite(e) && e / tol <= std::pow(2.0, order + 1)) ? 2 : 3;
    for (int i = 0; i < parts; ++i) out.push_back(fractions[k] / parts);
  }
  return out;
}

bool better(const oc::Result& a, const oc::Result& b) {  // a better than b
  if (a.success != b.success) return a.success;
  return a.cost < b.cost;
}

}  // namespace

OptimizeReport optimize(const ArmProblem& problem, const OptimizeOptions& options) {
  if (options.starts < 1) throw std::invalid_argument("optimize: starts must be >= 1");
  // File input happens before the clock starts (solve_seconds excludes file I/O).
  std::optional<oc::Trajectory> file_guess;
  std::optional<SavedDuals> file_duals;
  if (!options.guess && !problem.initial_guess.linear()) {
    file_guess = readTrajectory(problem.initial_guess.file, problem.joints());
    const std::string dp = dualsPathFor(problem.initial_guess.file);
    if (std::filesystem::exists(dp)) file_duals = readDuals(dp);
  }
  const SavedDuals* saved = options.guess ? options.guess_duals : (file_duals ? &*file_duals : nullptr);
  const bool from_file = options.guess != nullptr || file_guess.has_value();
  const auto t_start = Clock::now();
  const Context c(problem);
  auto note = [&](const std::string& s) {
    if (options.progress) options.progress(s);
  };

  OptimizeReport rep;
  rep.method = problem.transcription.method;
  rep.tolerance_given = problem.transcription.tolerance.has_value();
  rep.tolerance = problem.transcription.tolerance.value_or(kDefaultLocalErrorTolerance);

  auto record = [&](const std::string& phase, const oc::Transcription& tr, const oc::Result& r, double le) {
    SolveRecord s{phase, tr.intervals(), r.status, r.success, r.cost, r.iterations, r.solve_seconds,
                  r.function_seconds, le};
    rep.history.push_back(s);
    rep.iterations += r.iterations;
    rep.function_seconds += r.function_seconds;
    rep.solver_seconds += r.solver_seconds;
    char line[256];
    std::snprintf(line, sizeof line, "%s: %d intervals, %s, cost %.10g, %d iterations, %.3f s", phase.c_str(),
                  tr.intervals(), r.status.c_str(), r.cost, r.iterations, r.solve_seconds);
    std::string text = line;
    if (!std::isnan(le)) {
      std::snprintf(line, sizeof line, ", local error %.3g", le);
      text += line;
    }
    note(text);
  };

  // ---- starts on the first mesh ----
  // With a tolerance the mesh is the refinement's output: a warm start from a refined solution
  // starts on its mesh (else the solve would begin again from the coarse uniform one).
  oc::Mesh first_mesh(problem.transcription.intervals);
  if (saved && rep.tolerance_given && saved->success && saved->method == problem.transcription.method)
    first_mesh = oc::Mesh(saved->mesh);
  std::unique_ptr<oc::Transcription> tr = c.transcription(first_mesh);
  std::vector<Start> starts = make_starts(c, *tr, options, file_guess ? &*file_guess : nullptr);
  std::optional<Eigen::VectorXd> saved_z;
  if (from_file) {
    if (!saved) {
      rep.warm_start_note = "no saved multipliers: primal warm start";
    } else if (const std::string why = duals_mismatch(*saved, problem, *tr, starts[0].z0); !why.empty()) {
      rep.warm_start_note = saved->source + " not used (" + why + "): primal warm start";
    } else {
      starts[0].z0 = saved->z;  // the exact point the multipliers belong to
      starts[0].duals = &saved->duals;
      starts[0].description += " with multipliers";
      rep.dual_warm_start = true;
      rep.warm_start_note = "primal-dual warm start from " + saved->source;
    }
    note(rep.warm_start_note);
  }
  oc::Result best;
  bool have_best = false;
  std::size_t best_record = 0;
  for (std::size_t s = 0; s < starts.size(); ++s) {
    const std::string phase = "start " + std::to_string(s) + " (" + starts[s].description + ")";
    oc::Result r = solve(c, *tr, starts[s].z0, starts[s].warm, options, starts[s].duals);
    if (!r.success && (starts[s].warm != WarmStart::cold || starts[s].duals)) {
      record(phase + ", warm settings", *tr, r, kNaN);
      r = solve(c, *tr, starts[s].z0, WarmStart::cold, options);
    }
    record(phase, *tr, r, kNaN);
    if (!have_best || better(r, best)) {
      best = std::move(r);
      rep.start = static_cast<int>(s);
      rep.start_description = starts[s].description;
      have_best = true;
      best_record = rep.history.size() - 1;
    }
  }
  LocalError le = localError(*tr, best.z);
  rep.history[best_record].local_error = le.max;

  // ---- mesh refinement ----
  if (rep.tolerance_given && best.success) {
    std::vector<double> fractions = tr->mesh().fractions;
    for (int pass = 1; pass <= options.max_refinements && !(le.max <= rep.tolerance); ++pass) {
      std::vector<double> next = refine_mesh(fractions, le.per_interval, rep.tolerance, tr->order());
      if (static_cast<int>(next.size()) > options.max_intervals) {
        note("refinement stopped: the next mesh would have " + std::to_string(next.size()) + " intervals (cap " +
             std::to_string(options.max_intervals) + ")");
        break;
      }
      std::unique_ptr<oc::Transcription> finer = c.transcription(oc::Mesh(next));
      const Eigen::VectorXd z0 = interpolate_solution(*tr, best.z, *finer);
      oc::Result r = solve(c, *finer, z0, WarmStart::interpolated, options);
      if (!r.success) {
        // A warm start can stall; try once from the interpolated point with the cold settings.
        record("refinement " + std::to_string(pass) + " (warm)", *finer, r, kNaN);
        r = solve(c, *finer, z0, WarmStart::cold, options);
      }
      const LocalError le_next = r.success ? localError(*finer, r.z) : LocalError{kNaN, {}};
      record("refinement " + std::to_string(pass), *finer, r, le_next.max);
      ++rep.refinements;
      if (!r.success) {
        // Keep the last solved mesh: a valid optimum whose local error is over the tolerance
        // (the caller warns) beats a failed iterate.
        note("refinement " + std::to_string(pass) + " failed (" + r.status + "); keeping the " +
             std::to_string(tr->intervals()) + "-interval solution");
        break;
      }
      best = std::move(r);
      tr = std::move(finer);
      fractions = std::move(next);
      le = le_next;
    }
  }

  // ---- measurements of the final solution ----
  if (!best.success || le.per_interval.size() != tr->intervals()) le = localError(*tr, best.z);
  rep.local_error = le.max;
  rep.interval_errors = le.per_interval;
  rep.resimulation_error = resimulationError(*tr, best.z);
  rep.tolerance_met = le.max <= rep.tolerance;
  rep.intervals = tr->intervals();
  rep.mesh = tr->mesh().fractions;
  const int n = problem.joints();
  rep.peak_joint_force = Eigen::VectorXd::Zero(n);
  rep.peak_joint_torque = Eigen::VectorXd::Zero(n);
  {
    const JointLoadConstraint probe(c.problem.model, Eigen::VectorXd::Constant(n, kInf), Eigen::VectorXd::Constant(n, kInf));
    Eigen::VectorXd fn, rn;
    for (int j = 0; j < tr->nodes(); ++j) {
      probe.loadNorms(best.trajectory.x.col(j), best.trajectory.u.col(j), fn, rn);
      rep.peak_joint_force = rep.peak_joint_force.cwiseMax(fn);
      rep.peak_joint_torque = rep.peak_joint_torque.cwiseMax(rn);
    }
    const PeakLoads replayed = replayedPeakLoads(*tr, best.z, probe);
    rep.replayed_peak_joint_force = replayed.force;
    rep.replayed_peak_joint_torque = replayed.torque;
  }
  rep.peak_u = best.trajectory.u.cwiseAbs().rowwise().maxCoeff();
  if (best.hessian == "limited-memory" || best.hessian == "none" || problem.solver.name == "nlopt") {
    rep.hessian = problem.solver.name == "nlopt" ? "none (NLopt " + problem.solver.algorithm + ")" : best.hessian;
  } else {
    const bool dyn_exact = c.dynamics->hessian_is_exact();
    rep.hessian = std::string(dyn_exact ? "exact cost and dynamics"
                                        : "exact cost; dynamics second derivatives approximate (central differences "
                                          "of exact gradients)");
    if (c.loads)
      rep.hessian += c.loads->hessian_is_exact() ? "; exact joint-load constraint"
                                                 : "; joint-load constraint second derivatives approximate (central "
                                                   "differences of its exact Jacobian)";
  }
  rep.result = std::move(best);
  rep.solve_seconds = seconds_since(t_start);
  return rep;
}

nlohmann::json summaryJson(const ArmProblem& problem, const OptimizeReport& rep) {
  using json = nlohmann::json;
  const oc::Result& r = rep.result;
  json j;
  j["status"] = r.status;
  j["success"] = r.success;
  j["cost"] = jsonNumber(r.cost);
  j["duration"] = jsonNumber(r.duration);
  j["intervals"] = rep.intervals;
  j["iterations"] = rep.iterations;
  j["solve_seconds"] = rep.solve_seconds;
  j["function_seconds"] = rep.function_seconds;
  j["solver_seconds"] = rep.solver_seconds;
  j["max_defect"] = jsonNumber(r.max_defect);
  j["local_error"] = jsonNumber(rep.local_error);
  j["resimulation_error"] = jsonNumber(rep.resimulation_error);
  j["variables"] = r.variables;
  j["constraints"] = r.constraints;
  // Details beyond design.md's list.
  j["problem"] = problem.source;
  j["method"] = rep.method;
  j["solver"] = r.solver;
  j["solver_detail"] = r.detail;
  j["hessian"] = rep.hessian;
  j["max_violation"] = jsonNumber(r.max_violation);
  j["local_error_tolerance"] = rep.tolerance;
  j["local_error_tolerance_source"] = rep.tolerance_given ? "transcription.tolerance" : "default";
  j["tolerance_met"] = rep.tolerance_met;
  j["refinements"] = rep.refinements;
  if (rep.refinements > 0) {
    json mesh = json::array();
    for (double f : rep.mesh) mesh.push_back(f);
    j["mesh"] = mesh;  // interval lengths as fractions of T
  }
  j["start"] = {{"index", rep.start}, {"description", rep.start_description}};
  if (!rep.warm_start_note.empty())
    j["warm_start"] = {{"duals", rep.dual_warm_start}, {"note", rep.warm_start_note}};
  j["starts"] = static_cast<int>(std::count_if(rep.history.begin(), rep.history.end(), [](const SolveRecord& s) {
    return s.phase.rfind("start", 0) == 0;
  }));
  json h = json::array();
  for (const SolveRecord& s : rep.history)
    h.push_back({{"phase", s.phase}, {"intervals", s.intervals}, {"status", s.status}, {"success", s.success},
                 {"cost", jsonNumber(s.cost)}, {"iterations", s.iterations}, {"seconds", s.seconds},
                 {"function_seconds", s.function_seconds}, {"local_error", jsonNumber(s.local_error)}});
  j["history"] = h;
  j["peak_u"] = jsonArray(rep.peak_u);
  j["peak_joint_force"] = jsonArray(rep.peak_joint_force);
  j["peak_joint_torque"] = jsonArray(rep.peak_joint_torque);
  j["replayed_peak_joint_force"] = jsonArray(rep.replayed_peak_joint_force);
  j["replayed_peak_joint_torque"] = jsonArray(rep.replayed_peak_joint_torque);
  return j;
}

}  // namespace armopt::app
