#include "armopt/identification/local_polynomial.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace armopt::identification {

LocalPolynomialFit::LocalPolynomialFit(int degree, int max_derivative, int width)
    : degree_(degree), max_derivative_(max_derivative), width_(width) {
  if (degree < 0 || max_derivative < 0 || max_derivative > degree || width < degree + 1)
    throw std::invalid_argument("LocalPolynomialFit: need 0 <= max_derivative <= degree < width");
  x_.resize(width);
  V_.resize(width, degree + 1);
  weights_.resize(max_derivative + 1, width);
  qr_ = Eigen::HouseholderQR<Eigen::MatrixXd>(width, degree + 1);
}

const Eigen::MatrixXd& LocalPolynomialFit::weights(const Eigen::Ref<const Eigen::VectorXd>& x) {
  if (x.size() != width_) throw std::invalid_argument("LocalPolynomialFit: abscissae of the wrong size");
  reused_ = valid_ && (x - x_).cwiseAbs().maxCoeff() <= 1e-9;
  if (reused_) return weights_;
  x_ = x;
  for (int r = 0; r < width_; ++r) {
    double p = 1.0;
    for (int j = 0; j <= degree_; ++j, p *= x[r]) V_(r, j) = p;
  }
  // pinv(V) = R^-1 Q^T with the thin QR of V; only its first rows are wanted.
  qr_.compute(V_);
  thin_q_ = qr_.householderQ() * Eigen::MatrixXd::Identity(width_, degree_ + 1);
  r_inverse_ = qr_.matrixQR()
                   .topLeftCorner(degree_ + 1, degree_ + 1)
                   .triangularView<Eigen::Upper>()
                   .solve(Eigen::MatrixXd::Identity(degree_ + 1, degree_ + 1));
  weights_.noalias() = r_inverse_.topRows(max_derivative_ + 1) * thin_q_.transpose();
  valid_ = weights_.allFinite();
  if (!valid_) throw std::invalid_argument("LocalPolynomialFit: the window's times are not distinct");
  return weights_;
}

int windowStart(int k, int width, int samples) { return std::clamp(k - width / 2, 0, std::max(samples - width, 0)); }

}  // namespace armopt::identification
