#include "armopt/identification/excite.hpp"

#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/rnea.hpp"
#include "armopt/dynamics/simulate.hpp"
#include "armopt/identification/log.hpp"
#include "armopt/identification/shooting.hpp"

#include <nlopt.hpp>

#include <Eigen/Dense>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>

namespace armopt::identification {
namespace {

constexpr double kInfeasible = 1e6;  // criterion of a design whose information is singular

Eigen::MatrixXd checkedBounds(const Eigen::MatrixXd& given, int n, double half, const char* what) {
  if (given.size() == 0) {
    Eigen::MatrixXd b(n, 2);
    b.col(0).setConstant(-half);
    b.col(1).setConstant(half);
    return b;
  }
  if (given.rows() != n || given.cols() != 2)
    throw std::invalid_argument(std::string(what) + ": expected one [lo, hi] per joint (" + std::to_string(n) + ")");
  for (int i = 0; i < n; ++i)
    if (!(given(i, 1) > given(i, 0)) || !given.row(i).allFinite())
      throw std::invalid_argument(std::string(what) + ": joint " + std::to_string(i + 1) +
                                  " needs finite bounds with lo < hi");
  return given;
}

// The design problem: coefficients -> torques -> simulation with sensitivities -> criterion.
struct Design {
  const ParameterMap* map;
  int n = 0, L = 0;
  Eigen::VectorXd t;
  Eigen::MatrixXd basis;  // samples x 2L: sin, cos of each harmonic
  Eigen::MatrixXd ub;     // torque bounds
  Eigen::MatrixXd vb;     // velocity bounds
  Eigen::VectorXd x0;
  double sigma_q = 1e-3, sigma_qd = 0.0, max_substep = 0.01;
  int evaluations = 0;
  // Cache of the last evaluation (COBYLA asks for the objective and then the constraints at x).
  std::vector<double> last_x;
  double last_f = 0.0;
  Eigen::VectorXd last_violation;  // per joint: max |qd - mid| / half - 1
  // The best feasible point of every evaluation (COBYLA may end on an infeasible one).
  std::vector<double> best_x;
  double best_f = std::numeric_limits<double>::infinity();

  int dim() const { return n * 2 * L; }

  Eigen::MatrixXd torques(const std::vector<double>& c) const {
    Eigen::MatrixXd u(t.size(), n);
    for (int i = 0; i < n; ++i) {
      const Eigen::Map<const Eigen::VectorXd> ci(c.data() + static_cast<std::ptrdiff_t>(i) * 2 * L, 2 * L);
      const Eigen::VectorXd g = basis * ci;
      const double peak = g.cwiseAbs().maxCoeff();
      const double mid = 0.5 * (ub(i, 0) + ub(i, 1)), half = 0.5 * (ub(i, 1) - ub(i, 0));
      u.col(i) = Eigen::VectorXd::Constant(t.size(), mid) + (half / std::max(1.0, peak)) * g;
    }
    return u;
  }

  // log det of the relative covariance of theta, and the velocity-limit violations.
  void evaluate(const Eigen::MatrixXd& u, double& f, Eigen::VectorXd& violation) {
    ++evaluations;
    Eigen::MatrixXd qd;
    violation = Eigen::VectorXd::Constant(n, 0.0);
    try {
      const Eigen::MatrixXd C = predictedCovariance(*map, t, u, x0, sigma_q, sigma_qd, max_substep, &qd);
      const Eigen::VectorXd s = map->scale();
      const Eigen::MatrixXd rel = s.cwiseInverse().asDiagonal() * C * s.cwiseInverse().asDiagonal();
      Eigen::LLT<Eigen::MatrixXd> llt(rel);
      if (llt.info() != Eigen::Success || !rel.allFinite()) {
        f = kInfeasible;
      } else {
        f = 2.0 * llt.matrixL().toDenseMatrix().diagonal().array().log().sum();
      }
      for (int i = 0; i < n; ++i) {
        const double mid = 0.5 * (vb(i, 0) + vb(i, 1)), half = 0.5 * (vb(i, 1) - vb(i, 0));
        violation[i] = (qd.col(i).array() - mid).abs().maxCoeff() / half - 1.0;
      }
    } catch (const std::exception&) {
      f = kInfeasible;  // the simulation failed (absurd speeds): no design
      violation.setConstant(1e3);
    }
    if (!std::isfinite(f)) f = kInfeasible;
  }

  void at(const std::vector<double>& x) {
    if (x == last_x) return;
    last_x = x;
    evaluate(torques(x), last_f, last_violation);
    if (std::getenv("ARMOPT_DEBUG_EXCITE")) std::fprintf(stderr, "eval %d f %.4f viol %.4f\n", evaluations, last_f, last_violation.maxCoeff());
    if (last_violation.maxCoeff() <= 0.0 && last_f < best_f) {
      best_f = last_f;
      best_x = x;
    }
  }
};

double objective(const std::vector<double>& x, std::vector<double>& grad, void* data) {
  (void)grad;  // COBYLA is derivative-free
  auto* d = static_cast<Design*>(data);
  d->at(x);
  return d->last_f;
}

struct ConstraintData {
  Design* design;
  int joint;
};

double velocityConstraint(const std::vector<double>& x, std::vector<double>& grad, void* data) {
  (void)grad;
  auto* c = static_cast<ConstraintData*>(data);
  c->design->at(x);
  return c->design->last_violation[c->joint];
}

}  // namespace

Eigen::VectorXd restState(const dynamics::Model& model) {
  const int n = model.nq();
  dynamics::Data data(model);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(n);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);

  // Steepest descent on the potential energy V(q), whose gradient is the gravity torque
  // tau_g(q) = ID(q, 0, 0) (friction does nothing at qd = 0), with steps of at most 0.2 rad and
  // Armijo backtracking. A joint gravity cannot turn (a vertical axis) does not move.

  for (int it = 0; it < 5000; ++it) {
    const Eigen::VectorXd g = dynamics::inverseDynamics(model, data, q, zero, zero);
    const double gmax = g.cwiseAbs().maxCoeff();
    if (gmax < 1e-10) break;
    const double V0 = dynamics::potentialEnergy(model, data, q);
    double alpha = 0.2 / gmax;
    Eigen::VectorXd next = q - alpha * g;
    while (dynamics::potentialEnergy(model, data, next) > V0 - 1e-4 * alpha * g.squaredNorm() && alpha > 1e-12) {
      alpha *= 0.5;
      next = q - alpha * g;
    }
    if ((next - q).cwiseAbs().maxCoeff() < 1e-13) break;
    q = next;
  }
  for (int i = 0; i < n; ++i) q[i] = std::remainder(q[i], 2.0 * std::numbers::pi);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(2 * n);
  x.head(n) = q;
  return x;
}

Eigen::MatrixXd predictedCovariance(const ParameterMap& map, const Eigen::VectorXd& t, const Eigen::MatrixXd& u,
                                    const Eigen::VectorXd& x0, double sigma_q, double sigma_qd, double max_substep,
                                    Eigen::MatrixXd* qd) {
  const int n = map.joints(), nx = 2 * n, nf = map.nf(), nc = nx + nf;
  if (u.rows() != t.size() || u.cols() != n || x0.size() != nx)
    throw std::invalid_argument("predictedCovariance: sizes of t, u and x0 do not match the model");
  if (!(sigma_q > 0.0)) throw std::invalid_argument("predictedCovariance: sigma_q must be > 0");
  Log log;
  log.t = t;
  log.u = u;
  log.q = Eigen::MatrixXd::Zero(t.size(), n);
  log.qd = Eigen::MatrixXd(t.size(), 0);
  ShootingSimulator sim(map, max_substep);
  sim.setTheta(map.nominalTheta());
  Eigen::MatrixXd X, S;
  sim.simulate(log, 0, log.samples() - 1, x0, X, S);
  if (!X.allFinite() || !S.allFinite()) throw std::runtime_error("predictedCovariance: the simulation blew up");
  Eigen::MatrixXd F = Eigen::MatrixXd::Zero(nc, nc);  // columns (x0, theta)
  for (int k = 0; k < log.samples(); ++k) {
    const auto Sk = S.middleCols(static_cast<Eigen::Index>(k) * nc, nc);
    F.noalias() += Sk.topRows(n).transpose() * Sk.topRows(n) / (sigma_q * sigma_q);
    if (sigma_qd > 0.0) F.noalias() += Sk.bottomRows(n).transpose() * Sk.bottomRows(n) / (sigma_qd * sigma_qd);
  }
  if (qd) *qd = X.bottomRows(n).transpose();
  // Marginalise x0: the Schur complement of F_xx, in scaled theta; then to physical units.
  const Eigen::MatrixXd Fxx = F.topLeftCorner(nx, nx), Fxt = F.topRightCorner(nx, nf);
  const Eigen::MatrixXd Ftt = F.bottomRightCorner(nf, nf) - Fxt.transpose() * Fxx.ldlt().solve(Fxt);
  const Eigen::MatrixXd Cs = Ftt.inverse();
  const Eigen::VectorXd s = map.scale();
  return s.asDiagonal() * Cs * s.asDiagonal();
}

ExcitationResult designExcitation(const dynamics::Model& model, const ExcitationOptions& o) {
  const auto t_start = std::chrono::steady_clock::now();
  model.validate();
  const int n = model.nq();
  if (!(o.duration > 0.0) || !(o.rate > 0.0)) throw std::invalid_argument("excite: duration and rate must be > 0");
  if (o.harmonics < 1 || o.starts < 1 || o.max_evaluations < 1)
    throw std::invalid_argument("excite: harmonics, starts and max_evaluations must be >= 1");
  if (!(o.sigma_q > 0.0) || !(o.sigma_qd >= 0.0)) throw std::invalid_argument("excite: need sigma_q > 0, sigma_qd >= 0");
  const FitSpec spec = o.fit.densities.empty() ? FitSpec::all(n) : o.fit;
  const ParameterMap map(model, spec);
  if (map.nf() == 0) throw std::invalid_argument("excite: nothing to identify");

  Design d;
  d.map = &map;
  d.n = n;
  d.L = o.harmonics;
  d.t = dynamics::sampleTimes(o.duration, o.rate);
  d.ub = checkedBounds(o.bounds_u, n, 10.0, "--bounds-u");
  d.vb = checkedBounds(o.bounds_qd, n, 2.0 * std::numbers::pi, "--bounds-qd");
  d.x0 = o.x0.size() ? o.x0 : restState(model);
  if (d.x0.size() != 2 * n) throw std::invalid_argument("excite: x0 needs " + std::to_string(2 * n) + " entries");
  d.sigma_q = o.sigma_q;
  d.sigma_qd = o.sigma_qd;
  d.max_substep = o.max_substep > 0.0 ? o.max_substep : std::min(1.0 / o.rate, 0.01);
  const double f0 = o.base_frequency > 0.0 ? o.base_frequency : 1.0 / o.duration;
  d.basis.resize(d.t.size(), 2 * d.L);
  for (Eigen::Index k = 0; k < d.t.size(); ++k)
    for (int l = 0; l < d.L; ++l) {
      const double w = 2.0 * std::numbers::pi * (l + 1) * f0;
      d.basis(k, 2 * l) = std::sin(w * d.t[k]);
      d.basis(k, 2 * l + 1) = std::cos(w * d.t[k]);
    }

  ExcitationResult res;
  res.t = d.t;
  res.parameters = map.names();
  res.model_value = map.modelValues();

  // The plain sum-of-sines input: equal amplitudes, Schroeder phases phi_l = -pi l (l - 1) / L
  // (low crest factor), one phase offset per joint; scaled down until the velocity limits hold.
  std::vector<double> plain(static_cast<std::size_t>(d.dim()));
  for (int i = 0; i < n; ++i)
    for (int l = 0; l < d.L; ++l) {
      const double phi = -std::numbers::pi * (l + 1) * l / d.L + 2.0 * std::numbers::pi * i / n;
      plain[static_cast<std::size_t>(i * 2 * d.L + 2 * l)] = std::cos(phi);
      plain[static_cast<std::size_t>(i * 2 * d.L + 2 * l + 1)] = std::sin(phi);
    }
  // Normalised so that each joint's series peaks at 1 (full torque); then scaled down in steps of
  // 0.8 until the velocity limits hold.
  for (int i = 0; i < n; ++i) {
    Eigen::Map<Eigen::VectorXd> ci(plain.data() + static_cast<std::ptrdiff_t>(i) * 2 * d.L, 2 * d.L);
    const double peak = (d.basis * ci).cwiseAbs().maxCoeff();
    ci /= peak;
  }
  {
    double f = 0.0, scale = 1.0;
    Eigen::VectorXd violation;
    std::vector<double> x = plain;
    for (int attempt = 0; attempt < 12; ++attempt) {
      for (std::size_t k = 0; k < x.size(); ++k) x[k] = scale * plain[k];
      d.evaluate(d.torques(x), f, violation);
      if (violation.maxCoeff() <= 0.0 || attempt == 11) break;
      scale *= 0.8;
    }
    res.baseline_u = d.torques(x);
    res.baseline_scale = scale;
    res.baseline_log_det = f;
    res.baseline_std =
        predictedCovariance(map, d.t, res.baseline_u, d.x0, d.sigma_q, d.sigma_qd, d.max_substep).diagonal().cwiseSqrt();
    for (std::size_t k = 0; k < x.size(); ++k) plain[k] = x[k];  // the first start: the baseline itself
  }

  // Multi-start COBYLA.
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::vector<double> fallback_x;  // the least infeasible end point, if nothing feasible is found
  double fallback_violation = std::numeric_limits<double>::infinity();
  for (int s = 0; s < o.starts; ++s) {
    std::vector<double> x(static_cast<std::size_t>(d.dim()));
    if (s == 0) {
      x = plain;  // the baseline: a feasible start (when it is)
    } else {
      for (double& v : x) v = uniform(rng);
    }
    nlopt::opt opt(nlopt::LN_COBYLA, static_cast<unsigned>(d.dim()));
    opt.set_lower_bounds(-1.0);
    opt.set_upper_bounds(1.0);
    opt.set_min_objective(objective, &d);
    std::vector<ConstraintData> cons;
    cons.reserve(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) cons.push_back({&d, i});
    for (auto& c : cons) opt.add_inequality_constraint(velocityConstraint, &c, 1e-6);
    opt.set_maxeval(o.max_evaluations);
    opt.set_xtol_rel(1e-4);
    opt.set_ftol_abs(1e-4);  // log det: 1e-4 = 0.01 % in the product of the variances
    opt.set_initial_step(std::getenv("ARMOPT_STEP") ? std::atof(std::getenv("ARMOPT_STEP")) : 0.25);
    double f = 0.0;
    try {
      opt.optimize(x, f);
    } catch (const std::exception&) {
      // roundoff-limited and the like: the evaluations so far count
    }
    d.at(x);
    if (d.last_violation.maxCoeff() < fallback_violation) {
      fallback_violation = d.last_violation.maxCoeff();
      fallback_x = x;
    }
    ++res.starts;
  }
  res.feasible = !d.best_x.empty();
  const std::vector<double> chosen = res.feasible ? d.best_x : fallback_x;
  d.at(chosen);
  res.u = d.torques(chosen);
  res.log_det = d.last_f;
  res.max_velocity_ratio = 1.0 + d.last_violation.maxCoeff();
  res.predicted_std =
      predictedCovariance(map, d.t, res.u, d.x0, d.sigma_q, d.sigma_qd, d.max_substep).diagonal().cwiseSqrt();
  res.evaluations = d.evaluations;
  res.solve_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return res;
}

}  // namespace armopt::identification
