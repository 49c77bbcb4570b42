// Local polynomial least-squares fits (Savitzky & Golay 1964, "Smoothing and differentiation of
// data by simplified least squares procedures", Anal. Chem. 36(8)), in the samples' actual times,
// so that uneven sampling is fine.
//
// The fit around sample k uses a window of a fixed number of consecutive samples (`width`; shifted
// inwards at the ends of the log) and a polynomial of degree d in x = (t - t_k) / tau, tau half the
// window's span. Its value and derivatives at t_k are fixed linear combinations of the window's
// samples: the rows of the pseudo-inverse of the window's Vandermonde matrix. Those weights depend
// only on the window's normalised abscissae, which are the same for every interior sample of an
// evenly sampled log: they are computed once (thin QR, O(width d^2)) and reused while the abscissae
// agree to 1e-9 (a shift of 1e-9 tau in time, far below any sampling jitter that matters). The
// cost of a whole log is then O(rows x width x channels): linear in its length, never a solve
// over all rows.
#pragma once

#include <Eigen/Core>
#include <Eigen/QR>

namespace armopt::identification {

class LocalPolynomialFit {
 public:
  // Degree d >= 0, derivatives 0..max_derivative (<= d) evaluated, windows of `width` >= d + 1
  // samples.
  LocalPolynomialFit(int degree, int max_derivative, int width);

  int width() const { return width_; }
  int degree() const { return degree_; }

  // Weights for a window whose abscissae, relative to the evaluation point and divided by tau,
  // are x (width entries, distinct): row j (0..max_derivative) gives the j-th Taylor coefficient
  // c_j at x = 0, so that d^j y / dt^j = j! c_j / tau^j. Reused (no work) when x equals the
  // previous call's to 1e-9.
  const Eigen::MatrixXd& weights(const Eigen::Ref<const Eigen::VectorXd>& x);

  // Whether the last weights() call reused the previous weights.
  bool reused() const { return reused_; }

 private:
  int degree_, max_derivative_, width_;
  Eigen::VectorXd x_;
  Eigen::MatrixXd V_, weights_, thin_q_, r_inverse_;
  Eigen::HouseholderQR<Eigen::MatrixXd> qr_;
  bool valid_ = false, reused_ = false;
};

// First sample of the width-sample window around sample k of a log of `samples` rows: centred
// (k - width / 2), shifted inwards at the ends.
int windowStart(int k, int width, int samples);

}  // namespace armopt::identification
