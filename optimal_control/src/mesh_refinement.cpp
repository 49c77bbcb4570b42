#include "armopt/optimal_control/mesh_refinement.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace armopt::optimal_control {

// The previous solution on a new mesh: states by the cubic Hermite interpolant of each old
// interval (x_k, x_k+1 and slopes f_k, f_k+1; for Hermite-Simpson it is the collocation cubic),
// controls by the old transcription's own interpolant; T and the peak variable carried over.
Eigen::VectorXd interpolateSolution(const Transcription& from, const Eigen::VectorXd& z,
                                     const Transcription& to) {
  const int nx = from.nx(), nu = from.nu(), K = from.intervals();
  const Eigen::VectorXd t_old = from.nodeTimes(z);
  Eigen::VectorXd knots(K + 1);
  for (int k = 0; k <= K; ++k) knots(k) = t_old(from.knotNode(k));
  Eigen::MatrixXd f(nx, K + 1);
  for (int k = 0; k <= K; ++k) {
    Eigen::VectorXd fk(nx);
    from.dynamics().eval(z.segment(from.stateIndex(from.knotNode(k)), nx),
                         z.segment(from.controlIndex(from.knotNode(k)), nu), fk);
    f.col(k) = fk;
  }
  Eigen::VectorXd w = Eigen::VectorXd::Zero(to.numVariables());
  if (to.freeTime()) w(to.timeIndex()) = from.finalTime(z);
  if (to.hasPeak()) w(to.peakIndex()) = from.hasPeak() ? z(from.peakIndex()) : 0.0;
  const Eigen::VectorXd t_new = to.nodeTimes(w);
  Eigen::VectorXd u(nu);
  for (int j = 0; j < to.nodes(); ++j) {
    const double t = t_new(j);
    int k = static_cast<int>(std::upper_bound(knots.data(), knots.data() + K + 1, t) - knots.data()) - 1;
    k = std::clamp(k, 0, K - 1);
    const double h = knots(k + 1) - knots(k);
    const double s = std::clamp((t - knots(k)) / h, 0.0, 1.0);
    const double s2 = s * s, s3 = s2 * s;
    const auto x0 = z.segment(from.stateIndex(from.knotNode(k)), nx);
    const auto x1 = z.segment(from.stateIndex(from.knotNode(k + 1)), nx);
    w.segment(to.stateIndex(j), nx) = (2 * s3 - 3 * s2 + 1) * x0 + (s3 - 2 * s2 + s) * h * f.col(k) +
                                       (-2 * s3 + 3 * s2) * x1 + (s3 - s2) * h * f.col(k + 1);
    from.control(z, k, s, u);
    w.segment(to.controlIndex(j), nu) = u;
  }
  Eigen::VectorXd lo(to.numVariables()), hi(to.numVariables());
  to.variableBounds(lo, hi);
  return w.cwiseMax(lo).cwiseMin(hi);
}

std::vector<double> refineMesh(const std::vector<double>& fractions, const Eigen::VectorXd& errors, double tol,
                               int order, std::vector<int>* parts_out, double safety) {
  if (!(safety > 0.0 && safety <= 1.0)) throw std::invalid_argument("refineMesh: safety must be in (0, 1]");
  std::vector<double> out;
  if (parts_out) parts_out->clear();
  for (std::size_t k = 0; k < fractions.size(); ++k) {
    const double e = errors(static_cast<Eigen::Index>(k));
    int parts = 1;
    if (!(e <= tol)) {
      // m parts divide the error by m^(p+1): the least m that lands at safety * tol.
      parts = std::isfinite(e) ? static_cast<int>(std::ceil(std::pow(e / (safety * tol), 1.0 / (order + 1)))) : 4;
      parts = std::clamp(parts, 2, kMaxSplit);
    }
    if (parts_out) parts_out->push_back(parts);
    for (int i = 0; i < parts; ++i) out.push_back(fractions[k] / parts);
  }
  return out;
}

}  // namespace armopt::optimal_control
