#pragma once
// The small interface through which optimal_control sees a system: xdot = f(x, u), and optional
// path constraints lo <= g(x, u) <= hi. Nothing here knows about arms; a double integrator or a
// cart-pole implements these two classes in a few lines.

#include <Eigen/Core>

namespace armopt::optimal_control {

using ConstVectorRef = Eigen::Ref<const Eigen::VectorXd>;
using VectorRef = Eigen::Ref<Eigen::VectorXd>;
using MatrixRef = Eigen::Ref<Eigen::MatrixXd>;
using BoolMatrix = Eigen::Matrix<bool, Eigen::Dynamic, Eigen::Dynamic>;

/// Time-invariant continuous dynamics xdot = f(x, u), x in R^nx, u in R^nu.
///
/// The outputs are pre-sized by the caller (xdot: nx, A: nx x nx, B: nx x nu, H: (nx+nu) square);
/// implementations write into them and need not allocate. The transcriptions call these once per
/// node per NLP evaluation; the objects are used from one thread at a time.
class ContinuousDynamics {
 public:
  virtual ~ContinuousDynamics() = default;

  virtual int nx() const = 0;
  virtual int nu() const = 0;

  /// xdot = f(x, u).
  virtual void eval(const ConstVectorRef& x, const ConstVectorRef& u, VectorRef xdot) const = 0;

  /// xdot = f(x, u), A = df/dx (nx x nx) and B = df/du (nx x nu), dense.
  virtual void jacobian(const ConstVectorRef& x, const ConstVectorRef& u, VectorRef xdot,
                        MatrixRef A, MatrixRef B) const = 0;

  /// H = sum_k lambda_k d2 f_k / dz2 with z = (x, u), a symmetric (nx+nu) x (nx+nu) matrix
  /// (x block first, then u).
  ///
  /// The default is an APPROXIMATION: central differences of jacobian() with the step
  /// cbrt(eps) * max(1, |z_i|) per coordinate, then symmetrized; its error is about 1e-10
  /// relative for smooth f (truncation O(step^2) plus round-off O(eps/step)). It allocates a few
  /// small temporaries. Override it (and hessianIsExact()) when exact second derivatives are
  /// at hand.
  virtual void hessian(const ConstVectorRef& x, const ConstVectorRef& u, const ConstVectorRef& lambda,
                       MatrixRef H) const;

  /// True when hessian() is overridden with exact second derivatives (reported in the result).
  virtual bool hessianIsExact() const { return false; }

  /// Structural non-zeros of [A B] (nx x (nx+nu)); an entry marked false must be zero at every
  /// (x, u). Default: dense. Used for the sparsity pattern of the NLP's Jacobian.
  virtual BoolMatrix jacobianPattern() const;
};

/// Path constraint lower <= g(x, u) <= upper (ng rows), imposed at every node of the
/// transcription (knots and, for Hermite-Simpson, midpoints). Later used for joint-load limits.
/// Use +-infinity for a missing side; equal sides make an equality.
class PathConstraint {
 public:
  virtual ~PathConstraint() = default;

  virtual int ng() const = 0;

  /// lower, upper: pre-sized to ng.
  virtual void bounds(VectorRef lower, VectorRef upper) const = 0;

  virtual void eval(const ConstVectorRef& x, const ConstVectorRef& u, VectorRef g) const = 0;

  /// g, Gx = dg/dx (ng x nx), Gu = dg/du (ng x nu), dense.
  virtual void jacobian(const ConstVectorRef& x, const ConstVectorRef& u, VectorRef g, MatrixRef Gx,
                        MatrixRef Gu) const = 0;

  /// H = sum_k lambda_k d2 g_k / dz2, z = (x, u). Default: the same central-difference
  /// APPROXIMATION as ContinuousDynamics::hessian.
  virtual void hessian(const ConstVectorRef& x, const ConstVectorRef& u, const ConstVectorRef& lambda,
                       MatrixRef H) const;

  virtual bool hessianIsExact() const { return false; }
};

}  // namespace armopt::optimal_control
