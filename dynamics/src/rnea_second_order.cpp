// Second derivatives of the recursive Newton-Euler algorithm (see rnea_second_order.hpp).
#include "armopt/dynamics/rnea_second_order.hpp"

#include <array>
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace armopt::dynamics {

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

// The recursive Newton-Euler algorithm of inverseDynamics (rnea.hxx, Featherstone's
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

  HdRnea(const Model& model, const Data& data, const Eigen::Ref<const Eigen::VectorXd>& x,
         const Eigen::Ref<const Eigen::VectorXd>& a) {
    R.reserve(n);
    HV3<N, O> w_prev{}, v_prev{}, acc_a_prev{}, acc_l_prev{};
    for (int i = 0; i < n; ++i) {
      const Link& l = model.links[static_cast<std::size_t>(i)];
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
      const double m = data.mass[static_cast<std::size_t>(i)];
      const Eigen::Vector3d J = data.inertia[static_cast<std::size_t>(i)];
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
void rneaHessian(const Model& model, const Data& data, const Eigen::Ref<const Eigen::VectorXd>& x,
                 const Eigen::Ref<const Eigen::VectorXd>& a, const Eigen::Ref<const Eigen::VectorXd>& mu,
                 Eigen::MatrixXd& W) {
  const HdRnea<n, 2> r(model, data, x, a);
  HD<3 * n, 2> g;
  for (int i = 0; i < n; ++i) {
    const Link& l = model.links[static_cast<std::size_t>(i)];
    const Eigen::Vector3d s_ang = l.axis, s_lin = l.axis.cross(l.b);
    for (int j = 0; j < 3; ++j) {
      axpy(g, mu(i) * s_ang[j], r.fa[i][j]);
      axpy(g, mu(i) * s_lin[j], r.fl[i][j]);
    }
  }
  unpack_hessian(g, W);
}

// The rows' values g_r = w_r |y_r|^2 as order-O numbers in (q, qd, a), y_r the reaction load of
// the row (f_j, or r_j = S_j' (R_j n_P) with n_P the moment about the pin), as jointReactions
// computes them from the RNEA's forces.
template <int n, int O>
std::vector<HD<3 * n, O>> loadRows(const Model& model, const Data& data, std::span<const SquaredLoad> rows,
                                   const Eigen::Ref<const Eigen::VectorXd>& x,
                                   const Eigen::Ref<const Eigen::VectorXd>& a) {
  constexpr int N = 3 * n;
  const HdRnea<n, O> r(model, data, x, a);
  std::vector<HD<N, O>> out(rows.size());
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const int j = rows[k].joint;
    const double c = rows[k].weight;
    const Link& l = model.links[static_cast<std::size_t>(j)];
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
      const Eigen::Matrix<double, 3, 2> S = reactionBasis(l.axis);
      for (int col = 0; col < 2; ++col) {
        HD<N, O> rc;
        for (int i = 0; i < 3; ++i) axpy(rc, S(i, col), tau[i]);
        axpy(g, c, HD<N, O>(rc * rc));
      }
    }
  }
  return out;
}

template <int n>
void loadHessian(const Model& model, const Data& data, std::span<const SquaredLoad> rows,
                 const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& a,
                 const Eigen::Ref<const Eigen::VectorXd>& lambda, Eigen::MatrixXd& W, Eigen::VectorXd& dG_da) {
  const auto g = loadRows<n, 2>(model, data, rows, x, a);
  HD<3 * n, 2> G;
  for (std::size_t k = 0; k < rows.size(); ++k) axpy(G, lambda(static_cast<Eigen::Index>(k)), g[k]);
  unpack_hessian(G, W);
  dG_da.resize(n);
  for (int i = 0; i < n; ++i) dG_da(i) = G.g[2 * n + i];
}

template <int n>
void loadGradient(const Model& model, const Data& data, std::span<const SquaredLoad> rows,
                  const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& a,
                  Eigen::MatrixXd& Gy) {
  const auto g = loadRows<n, 1>(model, data, rows, x, a);
  Gy.resize(static_cast<Eigen::Index>(rows.size()), 3 * n);
  for (std::size_t k = 0; k < rows.size(); ++k)
    for (int i = 0; i < 3 * n; ++i) Gy(static_cast<Eigen::Index>(k), i) = g[k].g[i];
}

void requireSizes(const char* what, const Model& model, const Eigen::Ref<const Eigen::VectorXd>& x,
                  const Eigen::Ref<const Eigen::VectorXd>& a) {
  const int n = model.nq();
  if (n < 1 || n > kSecondOrderMaxLinks)
    throw std::invalid_argument(std::string(what) + ": compiled for 1 to " + std::to_string(kSecondOrderMaxLinks) +
                                " links, the model has " + std::to_string(n));
  if (x.size() != 2 * n || a.size() != n)
    throw std::invalid_argument(std::string(what) + ": x must have " + std::to_string(2 * n) + " entries and qdd " +
                                std::to_string(n));
}

}  // namespace

void inverseDynamicsHessian(const Model& model, const Data& data, const Eigen::Ref<const Eigen::VectorXd>& x,
                            const Eigen::Ref<const Eigen::VectorXd>& qdd, const Eigen::Ref<const Eigen::VectorXd>& mu,
                            Eigen::MatrixXd& W) {
  requireSizes("inverseDynamicsHessian", model, x, qdd);
  switch (model.nq()) {
    case 1: return rneaHessian<1>(model, data, x, qdd, mu, W);
    case 2: return rneaHessian<2>(model, data, x, qdd, mu, W);
    case 3: return rneaHessian<3>(model, data, x, qdd, mu, W);
    default: return rneaHessian<4>(model, data, x, qdd, mu, W);
  }
}

void squaredLoadGradient(const Model& model, const Data& data, std::span<const SquaredLoad> rows,
                         const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& qdd,
                         Eigen::MatrixXd& Gy) {
  requireSizes("squaredLoadGradient", model, x, qdd);
  switch (model.nq()) {
    case 1: return loadGradient<1>(model, data, rows, x, qdd, Gy);
    case 2: return loadGradient<2>(model, data, rows, x, qdd, Gy);
    case 3: return loadGradient<3>(model, data, rows, x, qdd, Gy);
    default: return loadGradient<4>(model, data, rows, x, qdd, Gy);
  }
}

void squaredLoadHessian(const Model& model, const Data& data, std::span<const SquaredLoad> rows,
                        const Eigen::Ref<const Eigen::VectorXd>& x, const Eigen::Ref<const Eigen::VectorXd>& qdd,
                        const Eigen::Ref<const Eigen::VectorXd>& lambda, Eigen::MatrixXd& W,
                        Eigen::VectorXd& dG_dqdd) {
  requireSizes("squaredLoadHessian", model, x, qdd);
  switch (model.nq()) {
    case 1: return loadHessian<1>(model, data, rows, x, qdd, lambda, W, dG_dqdd);
    case 2: return loadHessian<2>(model, data, rows, x, qdd, lambda, W, dG_dqdd);
    case 3: return loadHessian<3>(model, data, rows, x, qdd, lambda, W, dG_dqdd);
    default: return loadHessian<4>(model, data, rows, x, qdd, lambda, W, dG_dqdd);
  }
}

}  // namespace armopt::dynamics
