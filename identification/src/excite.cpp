#include "armopt/identification/excite.hpp"

#include "armopt/dynamics/data.hpp"
#include "armopt/dynamics/rnea.hpp"
#include "armopt/dynamics/simulate.hpp"
#include "armopt/identification/log.hpp"
#include "armopt/identification/shooting.hpp"

#include <nlopt.hpp>

#include <Eigen/Dense>

#include <chrono>
#include <memory>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <stdexcept>

namespace armopt::identification {
namespace {

constexpr double kInfeasible = 1e6;  // criterion of a design whose information is singular
// The designs keep their peak velocity 0.1 % under the limits: the estimator's RK4 (10 ms steps)
// and the replay by `armopt simulate` (DOPRI5, rtol 1e-10) differ by ~1e-5 relative in qd on
// the default arm, so the replayed motion stays within the limits too.
constexpr double kVelocityMargin = 1e-3;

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

// The design problem: coefficients -> torque shape -> the largest amplitude within the velocity
// limits -> simulation with sensitivities -> criterion.
struct Design {
  const ParameterMap* map;
  int n = 0, L = 0;
  Eigen::VectorXd t;
  Eigen::MatrixXd basis;  // samples x 2L: sin, cos of each harmonic
  Eigen::MatrixXd ub;     // torque bounds
  Eigen::MatrixXd vb;     // velocity bounds
  Eigen::VectorXd x0;
  double sigma_q = 1e-3, sigma_qd = 0.0, max_substep = 0.01;
  int evaluations = 0;       // criterion evaluations (simulations with sensitivities)
  int value_runs = 0;        // velocity checks (simulations without)
  std::unique_ptr<ShootingSimulator> sim;  // for the velocity checks
  double rest_ratio = -1.0;  // velocity ratio at amplitude 0 (the mid torques), once computed
  Log log;
  // Cache of the last point.
  std::vector<double> last_x;
  double last_f = 0.0, last_scale = 0.0, last_log_det = 0.0;
  ExcitationCriterion kind = ExcitationCriterion::LogDet;
  Eigen::MatrixXd last_u;

  int dim() const { return n * 2 * L; }

  // The torques of coefficients c at amplitude `scale` in (0, 1]: each joint's series divided by
  // the largest peak over the joints (relative to its bounds), so that at scale 1 the joint with
  // the largest one reaches its bound and the others keep their proportions.
  Eigen::MatrixXd torques(const std::vector<double>& c, double scale) const {
    Eigen::MatrixXd g(t.size(), n);
    double peak = 0.0;
    for (int i = 0; i < n; ++i) {
      const Eigen::Map<const Eigen::VectorXd> ci(c.data() + static_cast<std::ptrdiff_t>(i) * 2 * L, 2 * L);
      g.col(i) = basis * ci;
      peak = std::max(peak, g.col(i).cwiseAbs().maxCoeff());
    }
    Eigen::MatrixXd u(t.size(), n);
    for (int i = 0; i < n; ++i) {
      const double mid = 0.5 * (ub(i, 0) + ub(i, 1)), half = 0.5 * (ub(i, 1) - ub(i, 0));
      u.col(i) = Eigen::VectorXd::Constant(t.size(), mid) + (peak > 1e-12 ? scale * half / peak : 0.0) * g.col(i);
    }
    return u;
  }

  // max over joints and samples of |qd - mid| / half (<= 1: within the limits); 1e3 when the
  // simulation fails.
  double velocityRatio(const Eigen::MatrixXd& u) {
    ++value_runs;
    log.u = u;
    Eigen::MatrixXd X;
    try {
      sim->simulate(log, 0, log.samples() - 1, x0, X);
    } catch (const std::exception&) {
      return 1e3;
    }
    if (!X.allFinite()) return 1e3;
    double v = 0.0;
    for (int i = 0; i < n; ++i) {
      const double mid = 0.5 * (vb(i, 0) + vb(i, 1)), half = 0.5 * (vb(i, 1) - vb(i, 0));
      v = std::max(v, (X.row(n + i).array() - mid).abs().maxCoeff() / half);
    }
    return v;
  }

  // The largest amplitude s in (0, 1] whose motion stays within the velocity limits (with the
  // margin kVelocityMargin), 0 when none does. The peak velocity grows with s, smoothly though not
  // always monotonically: the root of r(s) = 1 - margin is bracketed in [0, 1] and found by the
  // Illinois variant of regula falsi, which converges superlinearly on the smooth r(s) (typically
  // 3-5 simulations without sensitivities, against 7 of a bisection to 1/64) and to a tight
  // tolerance, so that the criterion the optimiser sees is continuous in the coefficients instead
  // of jumping with a bisection's last digit. The amplitude returned is always one that was
  // simulated and found within the limits.
  double feasibleScale(const std::vector<double>& c) {
    const double target = 1.0 - kVelocityMargin;
    double hi = 1.0, g_hi = velocityRatio(torques(c, 1.0)) - target;
    if (g_hi <= 0.0) return 1.0;
    if (rest_ratio < 0.0) rest_ratio = velocityRatio(torques(c, 0.0));  // s = 0: mid torques, c-independent
    double lo = 0.0, g_lo = rest_ratio - target;
    if (g_lo > 0.0) return 0.0;
    int side = 0;
    for (int it = 0; it < 30 && hi - lo > 1e-7 * hi; ++it) {
      // Regula falsi, kept inside the bracket; Illinois: halve the function value of an end
      // retained twice, so that the bracket shrinks from both sides.
      double s = (lo * g_hi - hi * g_lo) / (g_hi - g_lo);
      if (!(s > lo && s < hi)) s = 0.5 * (lo + hi);
      const double g = velocityRatio(torques(c, s)) - target;
      if (g <= 0.0) {
        lo = s;
        g_lo = g;
        if (side == -1) g_hi *= 0.5;
        side = -1;
        if (g > -1e-6) break;  // within 1e-6 of the target, on the feasible side
      } else {
        hi = s;
        g_hi = g;
        if (side == 1) g_lo *= 0.5;
        side = 1;
      }
    }
    return lo;
  }

  // The criterion on the relative covariance of theta: its log det (D-optimal), or the log of
  // its trace (A-optimal: the sum of the relative variances, dominated by the worst-determined
  // parameter). log_det receives the log det in both cases (reported).
  double criterion(const Eigen::MatrixXd& u, double* log_det = nullptr) {
    ++evaluations;
    try {
      const Eigen::MatrixXd C = predictedCovariance(*map, t, u, x0, sigma_q, sigma_qd, max_substep);
      const Eigen::VectorXd s = map->scale().cwiseInverse();
      const Eigen::MatrixXd rel = s.asDiagonal() * C * s.asDiagonal();
      Eigen::LLT<Eigen::MatrixXd> llt(rel);
      if (llt.info() != Eigen::Success || !rel.allFinite()) return kInfeasible;
      const double ld = 2.0 * Eigen::MatrixXd(llt.matrixL()).diagonal().array().log().sum();
      if (log_det) *log_det = ld;
      const double f = kind == ExcitationCriterion::LogDet ? ld : std::log(rel.trace());
      return std::isfinite(f) ? f : kInfeasible;
    } catch (const std::exception&) {
      return kInfeasible;
    }
  }

  void at(const std::vector<double>& x) {
    if (x == last_x) return;
    last_x = x;
    last_scale = feasibleScale(x);
    last_u = torques(x, last_scale);
    last_log_det = kInfeasible;
    last_f = last_scale > 0.0 ? criterion(last_u, &last_log_det) : kInfeasible;
  }
};

double objective(const std::vector<double>& x, std::vector<double>& grad, void* data) {
  (void)grad;  // derivative-free
  auto* d = static_cast<Design*>(data);
  d->at(x);
  return d->last_f;
}

}  // namespace

ExcitationCriterion excitationCriterionFromString(const std::string& name) {
  if (name == "d" || name == "log-det" || name == "logdet") return ExcitationCriterion::LogDet;
  if (name == "a" || name == "trace") return ExcitationCriterion::Trace;
  throw std::invalid_argument("unknown criterion '" + name + "' (expected d (log det) or a (trace))");
}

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
  if (!(o.max_seconds >= 0.0)) throw std::invalid_argument("excite: max_seconds must be >= 0 (0: no time limit)");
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
  d.sim = std::make_unique<ShootingSimulator>(map, d.max_substep);
  d.kind = o.criterion;
  d.log.t = d.t;
  d.log.q = Eigen::MatrixXd::Zero(d.t.size(), n);
  d.log.qd = Eigen::MatrixXd(d.t.size(), 0);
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

  // The plain sum-of-sines input: on every joint equal amplitudes at every harmonic with Schroeder
  // phases phi_l = -pi l (l - 1) / L (a low crest factor), shifted by 2 pi i / n per joint, each
  // joint normalised to its own torque bound; then the largest amplitude within the velocity
  // limits, as for the designs.
  std::vector<double> plain(static_cast<std::size_t>(d.dim()));
  for (int i = 0; i < n; ++i) {
    Eigen::Map<Eigen::VectorXd> ci(plain.data() + static_cast<std::ptrdiff_t>(i) * 2 * d.L, 2 * d.L);
    for (int l = 0; l < d.L; ++l) {
      const double phi = -std::numbers::pi * (l + 1) * l / d.L + 2.0 * std::numbers::pi * i / n;
      ci[2 * l] = std::cos(phi);
      ci[2 * l + 1] = std::sin(phi);
    }
    const double peak = (d.basis * ci).cwiseAbs().maxCoeff();
    ci /= peak;
  }
  d.at(plain);
  res.baseline_u = d.last_u;
  res.baseline_scale = d.last_scale;
  res.baseline_log_det = d.last_log_det;

  // Multi-start BOBYQA on the shape coefficients (the amplitude follows from the velocity limits):
  // the first start is the sum-of-sines input itself, the others seeded random coefficients. Each
  // start runs to convergence or to its share of the evaluation and time budgets.
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  std::vector<double> best_x = plain;
  double best_f = d.last_f;
  const auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  };
  for (int s = 0; s < o.starts; ++s) {
    const double remaining = o.max_seconds > 0.0 ? o.max_seconds - elapsed() : 0.0;
    if (o.max_seconds > 0.0 && remaining <= 0.0) break;
    std::vector<double> x(static_cast<std::size_t>(d.dim()));
    if (s == 0)
      x = plain;
    else
      for (double& v : x) v = uniform(rng);
    nlopt::opt opt(nlopt::LN_BOBYQA, static_cast<unsigned>(d.dim()));
    opt.set_lower_bounds(-1.0);
    opt.set_upper_bounds(1.0);
    opt.set_min_objective(objective, &d);
    opt.set_maxeval(o.max_evaluations);
    if (o.max_seconds > 0.0) opt.set_maxtime(remaining / (o.starts - s));
    opt.set_xtol_rel(1e-4);
    opt.set_ftol_abs(1e-4);  // log det: 1e-4 = 0.01 % in the product of the variances
    // A tenth of the coefficients' range: BOBYQA's first model stays in the start's basin (0.4
    // ended ~1 worse in log det from the sum-of-sines start on the default arm).
    opt.set_initial_step(0.2);
    double f = 0.0;
    try {
      opt.optimize(x, f);
    } catch (const std::exception&) {
      // roundoff-limited and the like: x holds the best point so far
    }
    d.at(x);
    if (d.last_f < best_f) {
      best_f = d.last_f;
      best_x = x;
    }
    ++res.starts;
  }
  d.at(best_x);
  res.u = d.last_u;
  res.log_det = d.last_log_det;
  res.feasible = d.last_scale > 0.0;
  res.max_velocity_ratio = d.velocityRatio(res.u);
  res.predicted_std =
      predictedCovariance(map, d.t, res.u, d.x0, d.sigma_q, d.sigma_qd, d.max_substep).diagonal().cwiseSqrt();
  res.baseline_std = res.baseline_scale > 0.0
                         ? Eigen::VectorXd(predictedCovariance(map, d.t, res.baseline_u, d.x0, d.sigma_q, d.sigma_qd,
                                                               d.max_substep)
                                               .diagonal()
                                               .cwiseSqrt())
                         : Eigen::VectorXd::Constant(map.nf(), std::numeric_limits<double>::quiet_NaN());
  res.evaluations = d.evaluations;
  res.velocity_checks = d.value_runs;
  res.solve_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return res;
}

}  // namespace armopt::identification
