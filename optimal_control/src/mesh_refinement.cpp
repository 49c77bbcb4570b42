#include "armopt/optimal_control/mesh_refinement.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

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

namespace {

// The nodes of a transcription at final time T: times, quadrature weights w_j (the integral of L
// is sum_j w_j L_j: Simpson's for Hermite-Simpson, the trapezoid rule otherwise) and which are knots.
struct NodeGrid {
  Eigen::VectorXd t, w;
  int p = 1;
  bool knot(int j) const { return j % p == 0; }
};

NodeGrid nodeGrid(const Transcription& tr, const Eigen::VectorXd& z) {
  NodeGrid g;
  g.p = tr.nodesPerInterval();
  g.t = tr.nodeTimes(z);
  g.w = Eigen::VectorXd::Zero(tr.nodes());
  const double T = tr.finalTime(z);
  const std::vector<double> q = g.p == 2 ? std::vector<double>{1.0 / 6.0, 4.0 / 6.0, 1.0 / 6.0}
                                         : std::vector<double>{0.5, 0.5};
  for (int k = 0; k < tr.intervals(); ++k)
    for (int o = 0; o <= g.p; ++o) g.w(k * g.p + o) += T * tr.mesh().fractions[static_cast<std::size_t>(k)] * q[o];
  return g;
}

// Piecewise-linear interpolation at t of the columns of v sampled at the increasing times s, held
// beyond the ends.
Eigen::VectorXd lerp(const std::vector<double>& s, const Eigen::MatrixXd& v, double t) {
  const auto it = std::upper_bound(s.begin(), s.end(), t);
  if (it == s.begin()) return v.col(0);
  if (it == s.end()) return v.col(v.cols() - 1);
  const Eigen::Index i = it - s.begin();
  const double a = (t - s[static_cast<std::size_t>(i - 1)]) / (s[static_cast<std::size_t>(i)] - s[static_cast<std::size_t>(i - 1)]);
  return (1.0 - a) * v.col(i - 1) + a * v.col(i);
}

// Per-node values (rows x nodes of `from`) carried as densities: divided by the old weights,
// interpolated at the new nodes (knots from knots, midpoints from midpoints) and multiplied by
// the new weights.
Eigen::MatrixXd carryDensities(const Eigen::MatrixXd& values, const NodeGrid& from, const NodeGrid& to) {
  std::vector<double> s_knot, s_mid;
  std::vector<Eigen::Index> c_knot, c_mid;
  for (Eigen::Index j = 0; j < from.t.size(); ++j) {
    (from.knot(static_cast<int>(j)) ? s_knot : s_mid).push_back(from.t(j));
    (from.knot(static_cast<int>(j)) ? c_knot : c_mid).push_back(j);
  }
  const auto densities = [&](const std::vector<Eigen::Index>& cols) {
    Eigen::MatrixXd d(values.rows(), static_cast<Eigen::Index>(cols.size()));
    for (std::size_t c = 0; c < cols.size(); ++c) d.col(static_cast<Eigen::Index>(c)) = values.col(cols[c]) / from.w(cols[c]);
    return d;
  };
  const Eigen::MatrixXd d_knot = densities(c_knot), d_mid = densities(c_mid);
  Eigen::MatrixXd out(values.rows(), to.t.size());
  for (Eigen::Index j = 0; j < to.t.size(); ++j) {
    const bool knot = to.knot(static_cast<int>(j)) || s_mid.empty();
    out.col(j) = to.w(j) * (knot ? lerp(s_knot, d_knot, to.t(j)) : lerp(s_mid, d_mid, to.t(j)));
  }
  return out;
}

}  // namespace

Duals interpolateDuals(const Transcription& from, const Eigen::VectorXd& z, const Duals& duals, const Transcription& to,
                       const Eigen::VectorXd& z_to) {
  const int nx = from.nx(), nu = from.nu(), ng = from.ng(), nz = nx + nu;
  if (to.method() != from.method() || to.nx() != nx || to.nu() != nu || to.ng() != ng ||
      to.freeTime() != from.freeTime() || to.hasPeak() != from.hasPeak())
    throw std::invalid_argument("interpolateDuals: the two transcriptions are not of the same problem and method");
  if (z.size() != from.numVariables() || z_to.size() != to.numVariables() ||
      duals.lambda.size() != from.numConstraints() || duals.z_lower.size() != from.numVariables() ||
      duals.z_upper.size() != from.numVariables())
    throw std::invalid_argument("interpolateDuals: the point or its multipliers do not fit the first transcription (" +
                                std::to_string(duals.lambda.size()) + " multipliers for " +
                                std::to_string(from.numConstraints()) + " constraints)");
  const NodeGrid gf = nodeGrid(from, z), gt = nodeGrid(to, z_to);
  const int Mf = from.nodes(), Mt = to.nodes();
  Duals out;
  out.barrier = duals.barrier;
  out.lambda = Eigen::VectorXd::Zero(to.numConstraints());
  out.z_lower = Eigen::VectorXd::Zero(to.numVariables());
  out.z_upper = Eigen::VectorXd::Zero(to.numVariables());

  // Defects: per interval, R stencils of nx rows; Hermite-Simpson's first stencil is the Hermite one.
  const int R = from.numDefectRows() / (from.intervals() * nx);
  const bool hermite = from.method() == Transcription::Method::HermiteSimpson;
  std::vector<double> centres;
  Eigen::MatrixXd per_interval(R * nx, from.intervals());
  for (int k = 0; k < from.intervals(); ++k) {
    const double t0 = gf.t(from.knotNode(k)), t1 = gf.t(from.knotNode(k + 1));
    centres.push_back(0.5 * (t0 + t1));
    per_interval.col(k) = duals.lambda.segment(k * R * nx, R * nx);
    if (hermite) per_interval.col(k).head(nx) /= t1 - t0;
  }
  for (int k = 0; k < to.intervals(); ++k) {
    const double t0 = gt.t(to.knotNode(k)), t1 = gt.t(to.knotNode(k + 1));
    auto rows = out.lambda.segment(k * R * nx, R * nx);
    rows = lerp(centres, per_interval, 0.5 * (t0 + t1));
    if (hermite) rows.head(nx) *= t1 - t0;
  }

  // Path and peak rows, and the node variables' bound multipliers: densities.
  const int path0 = from.numDefectRows(), peak0f = path0 + Mf * ng, peak0t = to.numDefectRows() + Mt * ng;
  const int rows_per_node = ng + (from.hasPeak() ? 2 * nu : 0);
  Eigen::MatrixXd node_values(rows_per_node + 2 * nz, Mf);
  for (int j = 0; j < Mf; ++j) {
    node_values.col(j).head(ng) = duals.lambda.segment(path0 + j * ng, ng);
    if (from.hasPeak()) node_values.col(j).segment(ng, 2 * nu) = duals.lambda.segment(peak0f + 2 * nu * j, 2 * nu);
    node_values.col(j).segment(rows_per_node, nz) = duals.z_lower.segment(from.stateIndex(j), nz);
    node_values.col(j).tail(nz) = duals.z_upper.segment(from.stateIndex(j), nz);
  }
  const Eigen::MatrixXd carried = carryDensities(node_values, gf, gt);
  for (int j = 0; j < Mt; ++j) {
    out.lambda.segment(to.numDefectRows() + j * ng, ng) = carried.col(j).head(ng);
    if (to.hasPeak()) out.lambda.segment(peak0t + 2 * nu * j, 2 * nu) = carried.col(j).segment(ng, 2 * nu);
    out.z_lower.segment(to.stateIndex(j), nz) = carried.col(j).segment(rows_per_node, nz);
    out.z_upper.segment(to.stateIndex(j), nz) = carried.col(j).tail(nz);
  }
  if (to.hasPeak()) {
    // d/ds of the Lagrangian: the peak weight less the sum of |multipliers| of the peak rows (and
    // s's own bound multiplier); keep that sum.
    const double old_sum = duals.lambda.tail(2 * nu * Mf).cwiseAbs().sum();
    const double new_sum = out.lambda.tail(2 * nu * Mt).cwiseAbs().sum();
    if (new_sum > 0.0) out.lambda.tail(2 * nu * Mt) *= old_sum / new_sum;
  }

  // Point conditions keep their multipliers: the fixed boundary values, T and the peak variable.
  Eigen::VectorXd lo(to.numVariables()), hi(to.numVariables());
  to.variableBounds(lo, hi);
  for (const auto& [jt, jf] : {std::pair{0, 0}, std::pair{Mt - 1, Mf - 1}})
    for (int c = 0; c < nz; ++c) {
      const int it = to.stateIndex(jt) + c, iff = from.stateIndex(jf) + c;
      if (lo(it) == hi(it)) {
        out.z_lower(it) = duals.z_lower(iff);
        out.z_upper(it) = duals.z_upper(iff);
      }
    }
  for (const auto& [it, iff] : {std::pair{to.timeIndex(), from.timeIndex()}, std::pair{to.peakIndex(), from.peakIndex()}})
    if (it >= 0) {
      out.z_lower(it) = duals.z_lower(iff);
      out.z_upper(it) = duals.z_upper(iff);
    }
  return out;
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
