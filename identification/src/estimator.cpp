#include "armopt/identification/estimator.hpp"

#include "shooting_cost.hpp"

#include <ceres/ceres.h>
#include <ceres/covariance.h>

#include <Eigen/Dense>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <numeric>
#include <stdexcept>

namespace armopt::identification {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Smallest noise level used as a weight: a noise-free log still gets finite weights.
constexpr double kSigmaFloor = 1e-12;

std::string fmt(double v, const char* f = "%.3g") {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

std::string joinNames(const std::vector<std::string>& names) {
  std::string s;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (i) s += i + 1 == names.size() ? " and " : ", ";
    s += names[i];
  }
  return s;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

// Noise level of one channel from its residuals: RMS with a degrees-of-freedom correction, or
// 1.4826 MAD when robust.
double noiseLevel(const Eigen::MatrixXd& r, double dof_fraction, bool robust) {
  if (r.size() == 0) return 0.0;
  if (robust) {
    std::vector<double> v(r.data(), r.data() + r.size());
    const double m = median(v);
    for (double& x : v) x = std::abs(x - m);
    return 1.4826 * median(v);
  }
  return std::sqrt(r.squaredNorm() / (static_cast<double>(r.size()) * std::max(dof_fraction, 1e-6)));
}

struct Residuals {
  Eigen::MatrixXd q, qd;  // measured - simulated, samples x n (qd: samples x 0 without velocities)
};

// Raw residuals of the multiple-shooting solution (each segment from its own state) or, with one
// segment, of single shooting.
Residuals residualsOf(const ParameterMap& map, const Log& log, const Eigen::VectorXd& theta,
                      const std::vector<int>& bounds, const std::vector<Eigen::VectorXd>& states, double max_substep) {
  const int N = log.samples(), n = log.joints();
  Residuals r;
  r.q.resize(N, n);
  r.qd.resize(N, log.hasVelocities() ? n : 0);
  ShootingSimulator sim(map, max_substep);
  sim.setTheta(theta);
  Eigen::MatrixXd X;
  const int S = static_cast<int>(states.size());
  for (int j = 0; j < S; ++j) {
    const int first = bounds[j], last = bounds[j + 1];
    sim.simulate(log, first, last, states[j], X);
    const int upto = j + 1 < S ? last - 1 : last;
    for (int k = first; k <= upto; ++k) {
      r.q.row(k) = log.q.row(k) - X.col(k - first).head(n).transpose();
      if (log.hasVelocities()) r.qd.row(k) = log.qd.row(k) - X.col(k - first).tail(n).transpose();
    }
  }
  return r;
}

void configureCommon(ceres::Solver::Options& o, const EstimatorOptions& options) {
  o.minimizer_type = ceres::TRUST_REGION;
  o.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  o.max_num_iterations = options.max_iterations;
  o.num_threads = std::max(1, options.threads);
  o.minimizer_progress_to_stdout = options.verbose;
  o.logging_type = options.verbose ? ceres::PER_MINIMIZER_ITERATION : ceres::SILENT;
}

int iterationsOf(const ceres::Solver::Summary& s) { return s.num_successful_steps + s.num_unsuccessful_steps; }

void addThetaBlocks(ceres::Problem& problem, const ParameterMap& map, Eigen::VectorXd& theta, bool bounded = true) {
  const Eigen::VectorXd lb = map.lowerBounds();
  for (int j = 0; j < map.nf(); ++j) {
    problem.AddParameterBlock(&theta[j], 1);
    if (bounded) problem.SetParameterLowerBound(&theta[j], 0, lb[j]);
  }
}

// Whether a (scaled) parameter is within 5 % of its model value of its lower bound.
bool nearBound(const ParameterMap& map, const Eigen::VectorXd& theta) {
  const Eigen::VectorXd lb = map.lowerBounds();
  for (int j = 0; j < map.nf(); ++j)
    if (theta[j] - lb[j] < 0.05) return true;
  return false;
}

std::vector<double*> blocksOf(Eigen::VectorXd& theta, double* state, const ParameterMap& map) {
  std::vector<double*> blocks;
  for (int j = 0; j < map.nf(); ++j) blocks.push_back(&theta[j]);
  blocks.push_back(state);
  return blocks;
}

}  // namespace

Loss lossFromString(const std::string& name) {
  if (name == "huber") return Loss::Huber;
  if (name == "squared" || name == "none" || name == "l2") return Loss::Squared;
  throw std::invalid_argument("unknown loss '" + name + "' (expected huber or squared)");
}

Eigen::MatrixXd predict(const ParameterMap& map, const Log& log, const Eigen::VectorXd& theta, const Eigen::VectorXd& x0,
                        double max_substep) {
  ShootingSimulator sim(map, max_substep);
  sim.setTheta(theta);
  Eigen::MatrixXd X;
  sim.simulate(log, 0, log.samples() - 1, x0, X);
  return X;
}

Identifiability checkIdentifiability(const std::vector<std::string>& names, const Eigen::MatrixXd& F,
                                     const Eigen::MatrixXd& correlation, const EstimatorOptions& options) {
  const int nf = static_cast<int>(names.size());
  if (F.rows() != nf || F.cols() != nf)
    throw std::invalid_argument("checkIdentifiability: the information matrix must be " + std::to_string(nf) + " x " +
                                std::to_string(nf));
  Identifiability id;
  id.excited.assign(static_cast<std::size_t>(nf), true);
  std::vector<int> sub;
  for (int j = 0; j < nf; ++j) {
    const double f = F(j, j);
    const bool excited = std::isfinite(f) && f > 0.0 && 1.0 / std::sqrt(f) <= options.unexcited_relative_std;
    id.excited[j] = excited;
    if (excited) {
      sub.push_back(j);
    } else {
      const double rel = f > 0.0 ? 1.0 / std::sqrt(f) : std::numeric_limits<double>::infinity();
      id.warnings.push_back(names[j] + " is not excited by this log: its standard error would be " +
                            (std::isfinite(rel) ? fmt(100.0 * rel, "%.3g") + " %" : std::string("unbounded")) +
                            " of its model value even with every other parameter known: the fit holds it at its "
                            "model value and gives no standard error; record a log that moves the joints it acts "
                            "on (armopt excite designs one)");
    }
  }
  id.min_normalized_eigenvalue = sub.empty() ? 0.0 : 1.0;
  std::vector<std::vector<int>> groups;
  if (sub.size() >= 2) {
    const int m = static_cast<int>(sub.size());
    Eigen::MatrixXd Fs(m, m);
    for (int a = 0; a < m; ++a)
      for (int b = 0; b < m; ++b) Fs(a, b) = F(sub[a], sub[b]);
    const Eigen::VectorXd d = Fs.diagonal().cwiseSqrt().cwiseInverse();
    const Eigen::MatrixXd Nrm = d.asDiagonal() * Fs * d.asDiagonal();
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Nrm);
    id.min_normalized_eigenvalue = std::max(es.eigenvalues()[0], 0.0);
    for (int i = 0; i < m; ++i) {
      const double lambda = es.eigenvalues()[i];
      if (!(lambda < options.eigenvalue_threshold)) break;
      const Eigen::VectorXd v = es.eigenvectors().col(i);
      // The same direction in relative changes of the parameters (d undoes the normalisation): a
      // parameter the log determines poorly has a small share of v but moves as much as the others
      // along it (e.g. every density and k scaled together under zero torque), so it is named too.
      Eigen::VectorXd w = d.cwiseProduct(v);
      w /= w.cwiseAbs().maxCoeff();
      std::vector<int> group;
      std::vector<std::string> group_names;
      for (int a = 0; a < m; ++a)
        if (std::abs(v[a]) >= 0.25 || std::abs(w[a]) >= 0.25) {
          group.push_back(sub[a]);
          group_names.push_back(names[sub[a]]);
        }
      groups.push_back(group);
      id.warnings.push_back("the log barely separates " + joinNames(group_names) +
                            " (eigenvalue " + fmt(std::max(lambda, 0.0)) +
                            " of the normalized information matrix): only a combination of them is well "
                            "determined, their standard errors are large and strongly correlated");
    }
  }
  if (correlation.rows() == nf && correlation.cols() == nf) {
    for (int a = 0; a < nf; ++a)
      for (int b = a + 1; b < nf; ++b) {
        const double rho = correlation(a, b);
        if (!id.excited[a] || !id.excited[b] || !(std::abs(rho) > options.correlation_threshold)) continue;
        const bool named = std::any_of(groups.begin(), groups.end(), [&](const std::vector<int>& g) {
          return g.size() == 2 && g[0] == a && g[1] == b;
        });
        const std::string text = names[a] + " and " + names[b] + " are not separated by this log (correlation " +
                                 fmt(rho, "%.4f") + ")";
        if (named) {
          // Already named by its eigenvalue: add the correlation to that warning.
          for (auto& w : id.warnings)
            if (w.rfind("the log barely separates " + names[a] + " and " + names[b] + " ", 0) == 0)
              w += "; correlation " + fmt(rho, "%.4f");
        } else {
          id.warnings.push_back(text);
        }
      }
  }
  return id;
}

FitResult identify(const dynamics::Model& model, const Log& log, const FitSpec& spec, const EstimatorOptions& options) {
  const auto t_start = std::chrono::steady_clock::now();
  model.validate();
  const int n = model.nq(), nx = 2 * n, N = log.samples();
  if (log.joints() != n)
    throw std::invalid_argument(log.source + ": the log has " + std::to_string(log.joints()) + " joints, the model '" +
                                model.name + "' " + std::to_string(n));
  if (log.u.cols() != n || log.u.rows() != N || log.q.rows() != N || log.t.size() != N ||
      (log.hasVelocities() && (log.qd.rows() != N || log.qd.cols() != n)))
    throw std::invalid_argument(log.source + ": the log's columns have inconsistent sizes");
  for (int k = 1; k < N; ++k)
    if (!(log.t[k] > log.t[k - 1]))
      throw std::invalid_argument(log.source + ":" + std::to_string(log.lineOf(k)) + ": 't' does not increase");
  if (!(options.sigma_q >= 0.0) || !(options.sigma_qd >= 0.0))
    throw std::invalid_argument("identify: noise levels must be >= 0 (0 = estimate)");
  if (!(options.max_substep > 0.0)) throw std::invalid_argument("identify: max_substep must be > 0");
  if (!(options.huber_threshold > 0.0)) throw std::invalid_argument("identify: the Huber threshold must be > 0");
  const ParameterMap map(model, spec);
  const int nf = map.nf();
  if (nf == 0) throw std::invalid_argument("identify: nothing to fit (name densities and/or friction)");
  const bool has_qd = log.hasVelocities();
  const bool robust = options.loss == Loss::Huber;
  const int m = N * (has_qd ? nx : n);  // residuals of the final fit
  const int p = nf + nx;                // its unknowns
  if (m <= p)
    throw std::invalid_argument(log.source + ": " + std::to_string(N) + " samples give " + std::to_string(m) +
                                " measured values, too few for " + std::to_string(p) + " unknowns");

  FitResult res;
  res.parameters = map.names();
  res.model_value = map.modelValues();
  res.residuals = m;
  res.unknowns = p;

  // ---- 1. equation error ----
  const SmoothedLog sm = smoothLog(log, options.smoothing);
  Eigen::VectorXd theta;
  if (options.start.size() > 0) {
    if (options.start.size() != nf)
      throw std::invalid_argument("identify: the start has " + std::to_string(options.start.size()) + " values for " +
                                  std::to_string(nf) + " fitted parameters");
    theta = map.scaled(options.start);
  } else {
    theta = equationError(map, log, sm).theta;
  }
  theta = theta.cwiseMax(map.lowerBounds());
  res.start = map.physical(theta);

  res.sigma_q_estimated = !(options.sigma_q > 0.0);
  res.sigma_qd_estimated = has_qd && !(options.sigma_qd > 0.0);
  double sigma_q =
      res.sigma_q_estimated ? std::max(robust ? sm.sigma_q_robust : sm.sigma_q, kSigmaFloor) : options.sigma_q;
  double sigma_qd =
      has_qd ? (res.sigma_qd_estimated ? std::max(robust ? sm.sigma_qd_robust : sm.sigma_qd, kSigmaFloor)
                                       : options.sigma_qd)
             : 0.0;
  // Median sample interval, for the velocity scale of the continuity residuals without logged qd.
  std::vector<double> dts(static_cast<std::size_t>(N - 1));
  for (int k = 0; k + 1 < N; ++k) dts[k] = log.t[k + 1] - log.t[k];
  const double dt_median = median(dts);

  auto weightsFor = [&](double sq, double sqd, bool huber) {
    detail::Weights w;
    w.q = 1.0 / sq;
    w.qd = has_qd ? 1.0 / sqd : 0.0;
    w.continuity_q = options.continuity_weight / sq;
    w.continuity_qd = options.continuity_weight / (has_qd ? sqd : sq / dt_median);
    if (huber) w.huber = options.huber_threshold;
    return w;
  };
  auto updateSigmas = [&](const Residuals& r) {
    const double dof = 1.0 - static_cast<double>(p) / m;
    if (res.sigma_q_estimated) sigma_q = std::max(noiseLevel(r.q, dof, robust), kSigmaFloor);
    if (res.sigma_qd_estimated) sigma_qd = std::max(noiseLevel(r.qd, dof, robust), kSigmaFloor);
  };

  // ---- 2. multiple shooting ----
  // A fit stuck far from the optimum leaves residuals well above what the model-free smoothing of
  // stage 1 leaves (local polynomials follow any smooth motion to about the noise): then the
  // segments are too long for this log (fast or chaotic motion, where errors of the start grow
  // within a segment beyond the basin of the fit) and the stage is redone, from the equation-error
  // start, with segments half as long, down to `min_segment_samples` samples.
  const double ms_substep = std::max(options.max_substep, options.multiple_shooting_substep);
  const Eigen::VectorXd theta_start = theta;
  std::vector<int> bounds;
  std::vector<Eigen::VectorXd> states;
  int S = 1;
  bool ms_ok = false;  // the multiple-shooting optimum, for when single shooting cannot reach it
  Eigen::VectorXd theta_ms;
  Residuals ms_residuals;
  for (double segment = options.segment_duration;; segment *= 0.5) {
    S = segment > 0.0 ? static_cast<int>(std::lround(log.duration() / segment)) : 1;
    S = std::clamp(S, 1, std::max(1, (N - 1) / std::max(2, options.min_segment_samples)));
    bounds.assign(static_cast<std::size_t>(S + 1), 0);
    for (int j = 0; j <= S; ++j) bounds[j] = static_cast<int>(std::lround(static_cast<double>(j) * (N - 1) / S));
    states.assign(static_cast<std::size_t>(S), Eigen::VectorXd(nx));
    for (int j = 0; j < S; ++j) {
      states[j].head(n) = sm.q.row(bounds[j]).transpose();
      states[j].tail(n) = sm.qd.row(bounds[j]).transpose();
    }
    theta = theta_start;
    res.segments = S;
    if (S < 2) break;
    ceres::Problem problem;
    addThetaBlocks(problem, map, theta);
    // Squared loss here even when the robust loss is asked for: far from the optimum nearly every
    // residual exceeds Huber's threshold (a few sigma) and Levenberg-Marquardt on the linear part
    // of the loss crawls. This stage only has to reach the basin, which outliers barely move.
    const detail::Weights w = weightsFor(sigma_q, sigma_qd, false);
    std::vector<const detail::ShootingCost*> costs;
    for (int j = 0; j < S; ++j) {
      const bool continuity = j + 1 < S;
      auto* cost = new detail::ShootingCost(map, log, bounds[j], bounds[j + 1], continuity, w, ms_substep,
                                            options.derivatives);
      std::vector<double*> blocks = blocksOf(theta, states[j].data(), map);
      if (continuity) blocks.push_back(states[j + 1].data());
      problem.AddResidualBlock(cost, nullptr, blocks);
      costs.push_back(cost);
    }
    ceres::Solver::Options o;
    configureCommon(o, options);
    o.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    o.initial_trust_region_radius = options.multiple_shooting_radius;
    // The polish that follows converges tightly; here a good basin is enough.
    o.function_tolerance = 1e-6;
    o.parameter_tolerance = 1e-6;
    o.gradient_tolerance = 1e-10;
    ceres::Solver::Summary summary;
    ceres::Solve(o, &problem, &summary);
    res.iterations_multiple_shooting += iterationsOf(summary);
    res.jacobian_evaluations += static_cast<int>(costs[0]->simulations(true));  // each segment once per evaluation
    if (summary.termination_type == ceres::FAILURE) {
      res.warnings.push_back("the multiple-shooting stage failed (" + summary.message +
                             "); the single-shooting fit started from the equation-error estimate");
      theta = theta_start;
      break;
    }
    const Residuals r = residualsOf(map, log, theta, bounds, states, ms_substep);
    const double rms_q = std::sqrt(r.q.squaredNorm() / static_cast<double>(r.q.size()));
    const bool stuck = rms_q > options.stuck_factor * std::max(sm.sigma_q, kSigmaFloor);
    const bool shorter = (N - 1) / (2 * S) >= std::max(2, options.min_segment_samples);
    if (!stuck || !shorter) {
      updateSigmas(r);
      ms_ok = true;
      theta_ms = theta;
      ms_residuals = r;
      break;
    }
  }

  // ---- 3. single shooting ----
  Eigen::VectorXd x0 = states[0];
  std::unique_ptr<ceres::Problem> problem;
  detail::ShootingCost* single = nullptr;
  ceres::Solver::Summary summary;
  // Parameters the log does not excite are held at their model values in this stage (see the
  // identifiability check below): free, they would wander with the noise.
  std::vector<bool> held(static_cast<std::size_t>(nf), false);
  bool problem_bounded = false;
  auto makeSingle = [&](bool bounded) {
    if (single) res.jacobian_evaluations += static_cast<int>(single->simulations(true));
    problem = std::make_unique<ceres::Problem>();
    addThetaBlocks(*problem, map, theta, bounded);
    single = new detail::ShootingCost(map, log, 0, N - 1, false, weightsFor(sigma_q, sigma_qd, robust),
                                      options.max_substep, options.derivatives);
    problem->AddResidualBlock(single, nullptr, blocksOf(theta, x0.data(), map));
    for (int j = 0; j < nf; ++j)
      if (held[j]) problem->SetParameterBlockConstant(&theta[j]);
    problem_bounded = bounded;
  };
  // The Jacobian of the current problem at the current point (answered by the memo when there).
  auto jacobianNow = [&]() {
    if (const Eigen::MatrixXd* kept = single->jacobianAt(theta, x0)) return Eigen::MatrixXd(*kept);
    ceres::Problem::EvaluateOptions eo;
    eo.parameter_blocks = blocksOf(theta, x0.data(), map);
    double c = 0.0;
    ceres::CRSMatrix crs;
    problem->Evaluate(eo, &c, nullptr, nullptr, &crs);
    if (const Eigen::MatrixXd* kept = single->jacobianAt(theta, x0)) return Eigen::MatrixXd(*kept);
    return Eigen::MatrixXd();  // the evaluation failed
  };
  // Information of theta (scaled = relative to the model's values) with x0 marginalised out: the
  // part of J_theta orthogonal to the columns of J_x0, divided by the residual variance.
  auto informationOf = [&](const Eigen::MatrixXd& Jfull, double s2) {
    Eigen::MatrixXd Jt = Jfull.leftCols(nf);
    const Eigen::MatrixXd Js = Jfull.rightCols(nx);
    const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(Js);
    Jt -= Js * qr.solve(Jt);
    return Eigen::MatrixXd((Jt.transpose() * Jt) / s2);
  };
  // Bounds cost this stage one simulation with sensitivities per iteration (Ceres evaluates the
  // Jacobian at every candidate of a bounded problem, even the one that ends the fit), so they
  // are set only when a parameter starts near its bound or the unbounded fit crosses one, in
  // which case the fit is redone with them from the clamped point. `fresh`: new weights.
  auto solveSingle = [&](bool fresh) {
    const bool bounded = nearBound(map, theta);
    if (fresh || !problem || bounded != problem_bounded) makeSingle(bounded);
    ceres::Solver::Options o;
    configureCommon(o, options);
    o.linear_solver_type = ceres::DENSE_QR;
    // From the multiple-shooting optimum Gauss-Newton steps are safe: start with negligible
    // Levenberg-Marquardt damping (Ceres' default radius 1e4 damps the weakly determined
    // directions and turns quadratic convergence into linear convergence at ~0.1 per iteration).
    o.initial_trust_region_radius = 1e10;
    o.function_tolerance = options.function_tolerance;
    o.parameter_tolerance = options.parameter_tolerance;
    o.gradient_tolerance = options.gradient_tolerance;
    ceres::Solve(o, problem.get(), &summary);
    res.iterations_single_shooting += iterationsOf(summary);
    if (!bounded && (theta.array() < map.lowerBounds().array()).any()) {
      theta = theta.cwiseMax(map.lowerBounds());
      makeSingle(true);
      ceres::Solve(o, problem.get(), &summary);
      res.iterations_single_shooting += iterationsOf(summary);
    }
  };
  // Which parameters does the log excite? Checked at the start of this stage, from the Jacobian
  // that its first iteration needs anyway (the memo keeps it for Ceres).
  makeSingle(nearBound(map, theta));
  // How much the simulated angles amplify a change of the initial state over the log (from the
  // same Jacobian): max_k |dq_k/dx0|_F / |dq_0/dx0|_F. It grows about linearly on a regular
  // motion (~10-100 over 10 s on the default arm) and exponentially on a chaotic one.
  double amplification = 0.0;
  {
    const Eigen::MatrixXd J0 = jacobianNow();
    if (J0.size() > 0) {
      const int rps = has_qd ? nx : n;
      const double first = J0.block(0, nf, n, nx).norm();
      for (int k = 0; k < N; ++k)
        amplification = std::max(amplification, J0.block(static_cast<Eigen::Index>(k) * rps, nf, n, nx).norm());
      amplification = first > 0.0 ? amplification / first : std::numeric_limits<double>::infinity();
      const Identifiability pre = checkIdentifiability(map.names(), informationOf(J0, 1.0), Eigen::MatrixXd(), options);
      const Eigen::VectorXd nominal = map.nominalTheta();
      bool any = false;
      for (int j = 0; j < nf; ++j)
        if (!pre.excited[j]) {
          held[j] = any = true;
          theta[j] = nominal[j];
        }
      if (any) makeSingle(nearBound(map, theta));
    }
  }
  // Single shooting over the whole log cannot be trusted when the motion is too sensitive to its
  // start (chaotic, or fast and barely damped): beyond `max_amplification` the estimator's own
  // integration error (~1e-9 rad at 2 ms steps) grows past realistic noise levels, the basin of the
  // fit shrinks below any start, and the fit wanders off (on the chaotic test log, to a bound). The
  // multiple-shooting estimates are reported instead, without standard errors: its continuity
  // penalties make its covariance no honest error bar, and the single-shooting one is not
  // available.
  const bool single_failed = ms_ok && !(amplification <= options.max_amplification);
  if (!single_failed) solveSingle(false);
  const std::vector<int> whole{0, N - 1};
  Residuals r = residualsOf(map, log, theta, whole, {x0}, options.max_substep);
  // The solve's last Jacobian, if it was taken at the optimum (the memo of the cost function):
  // reused for the information matrix instead of another simulation.
  Eigen::MatrixXd J;
  auto keepJ = [&]() {
    const Eigen::MatrixXd* kept = single->jacobianAt(theta, x0);
    J = kept ? *kept : Eigen::MatrixXd();
  };
  keepJ();
  {
    // The weights of this fit come from the multiple-shooting residuals. A common factor on every
    // weight does not move the optimum (the covariance is rescaled by s^2 below), but a changed
    // ratio of the angle and velocity weights does: when the final residuals move that ratio by
    // more than 30 %, polish once more (a few iterations). Smaller changes cost well under 1 % of
    // efficiency.
    // With the robust loss the noise level also sets Huber's threshold, so any change of it moves
    // the optimum: repeat until it settles (to 5 %; at most three more polishes).
    for (int round = 0; round < 4 && !single_failed; ++round) {
      const double sq = sigma_q, sqd = sigma_qd;
      updateSigmas(r);
      const bool moved =
          robust ? (std::abs(sigma_q / sq - 1.0) > 0.05 || (has_qd && std::abs(sigma_qd / sqd - 1.0) > 0.05))
                 : (has_qd && std::abs((sigma_q / sigma_qd) / (sq / sqd) - 1.0) > 0.3);
      if (!moved || round == 3) break;
      solveSingle(true);
      r = residualsOf(map, log, theta, whole, {x0}, options.max_substep);
      keepJ();
    }
  }
  if (single_failed) {
    theta = theta_ms;
    x0 = states[0];
    r = ms_residuals;
    makeSingle(nearBound(map, theta));
    res.warnings.push_back(
        "the log's motion is too sensitive to its initial state for one simulation of the whole " +
        fmt(log.duration(), "%.3g") + " s (a change of the initial state grows " + fmt(amplification, "%.2g") +
        "-fold: chaotic, or fast and barely damped), so the single-shooting fit was skipped: the estimates are "
        "those of multiple shooting over " + std::to_string(S) + " segments and have no standard errors; fit "
        "shorter pieces of the log (a few seconds each) for them");
    summary = ceres::Solver::Summary();
  }
  res.termination = single_failed ? std::string("multiple shooting only") : summary.message;
  res.converged = !single_failed && summary.termination_type == ceres::CONVERGENCE;
  res.iterations = res.iterations_multiple_shooting + res.iterations_single_shooting;
  res.sigma_q = sigma_q;
  res.sigma_qd = sigma_qd;
  res.rms_residual = std::sqrt(r.q.squaredNorm() / static_cast<double>(r.q.size()));
  res.rms_residual_qd = has_qd ? std::sqrt(r.qd.squaredNorm() / static_cast<double>(r.qd.size())) : 0.0;

  // ---- covariance ----
  std::vector<double*> blocks = blocksOf(theta, x0.data(), map);
  if (J.size() == 0) J = jacobianNow();
  double cost = 0.0;
  {
    ceres::Problem::EvaluateOptions eo;
    eo.parameter_blocks = blocks;
    problem->Evaluate(eo, &cost, nullptr, nullptr, nullptr);  // answered by the memo
  }
  const double ssr = 2.0 * cost;
  const bool scale_by_residuals = (res.sigma_q_estimated || res.sigma_qd_estimated) && !robust;
  const double s2 = scale_by_residuals ? ssr / (m - p) : 1.0;
  {
    // Reduced chi-square with the final noise levels (1 when they are estimated).
    double chi = r.q.squaredNorm() / (sigma_q * sigma_q);
    if (has_qd) chi += r.qd.squaredNorm() / (sigma_qd * sigma_qd);
    res.residual_variance = chi / (m - p);
  }
  if (single_failed) J = Eigen::MatrixXd();  // no information to trust (see above)
  Eigen::MatrixXd F = J.size() > 0 ? informationOf(J, s2) : Eigen::MatrixXd::Zero(nf, nf);
  Identifiability first = single_failed ? Identifiability{std::vector<bool>(static_cast<std::size_t>(nf), true), {}, 0.0}
                                        : checkIdentifiability(map.names(), F, Eigen::MatrixXd(), options);
  if (!single_failed) {
    // A parameter found unexcited only now (rare: the start check passed it) is held too, and
    // the fit redone once without it.
    bool newly = false;
    const Eigen::VectorXd nominal = map.nominalTheta();
    for (int j = 0; j < nf; ++j)
      if (!first.excited[j] && !held[j]) {
        held[j] = newly = true;
        theta[j] = nominal[j];
      }
    if (newly) {
      makeSingle(nearBound(map, theta));
      solveSingle(false);
      r = residualsOf(map, log, theta, whole, {x0}, options.max_substep);
      res.termination = summary.message;
      res.converged = summary.termination_type == ceres::CONVERGENCE;
      res.iterations = res.iterations_multiple_shooting + res.iterations_single_shooting;
      res.rms_residual = std::sqrt(r.q.squaredNorm() / static_cast<double>(r.q.size()));
      res.rms_residual_qd = has_qd ? std::sqrt(r.qd.squaredNorm() / static_cast<double>(r.qd.size())) : 0.0;
      J = jacobianNow();
      ceres::Problem::EvaluateOptions eo;
      eo.parameter_blocks = blocks;
      problem->Evaluate(eo, &cost, nullptr, nullptr, nullptr);
      F = J.size() > 0 ? informationOf(J, s2) : Eigen::MatrixXd::Zero(nf, nf);
      first = checkIdentifiability(map.names(), F, Eigen::MatrixXd(), options);
    }
    for (int j = 0; j < nf; ++j)
      if (held[j]) first.excited[j] = false;
  }
  res.excited = first.excited;

  res.joint_covariance = Eigen::MatrixXd::Constant(nf + nx, nf + nx, kNaN);
  bool covariance_ok = false;
  {
    for (int j = 0; j < nf; ++j)
      if (!res.excited[j]) problem->SetParameterBlockConstant(&theta[j]);
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.num_threads = std::max(1, options.threads);
    ceres::Covariance covariance(co);
    std::vector<const double*> cblocks(blocks.begin(), blocks.end());
    if (!single_failed && covariance.Compute(cblocks, problem.get())) {
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> C(nf + nx, nf + nx);
      if (covariance.GetCovarianceMatrix(cblocks, C.data())) {
        Eigen::VectorXd d = Eigen::VectorXd::Ones(nf + nx);
        d.head(nf) = map.scale();
        res.joint_covariance = s2 * d.asDiagonal() * Eigen::MatrixXd(C) * d.asDiagonal();
        for (int j = 0; j < nf; ++j)
          if (!res.excited[j]) {
            res.joint_covariance.row(j).setConstant(kNaN);
            res.joint_covariance.col(j).setConstant(kNaN);
          }
        covariance_ok = true;
      }
    }
    for (int j = 0; j < nf; ++j)
      if (!res.excited[j]) problem->SetParameterBlockVariable(&theta[j]);
  }
  if (!covariance_ok && !single_failed && J.rows() > 0) {
    // Ceres refuses a Jacobian whose reciprocal condition number (of J^T J) is below 1e-14, which
    // columns of very different scale reach without any identifiability problem: e.g. a log with
    // exact (noise-free) velocities next to noisy angles weights one channel 1e6x the other. The
    // same covariance, (J^T J)^-1 at the optimum, is then taken here with the columns of J
    // scaled to unit norm first (Jacobi scaling, which removes that imbalance), by SVD, with
    // the same test on the scaled singular values.
    std::vector<int> cols;
    for (int j = 0; j < nf; ++j)
      if (res.excited[j]) cols.push_back(j);
    for (int i = 0; i < nx; ++i) cols.push_back(nf + i);
    const int c = static_cast<int>(cols.size());
    Eigen::MatrixXd Js(J.rows(), c);
    Eigen::VectorXd norms(c);
    for (int k = 0; k < c; ++k) {
      Js.col(k) = J.col(cols[k]);
      norms[k] = Js.col(k).norm();
      if (norms[k] > 0.0) Js.col(k) /= norms[k];
    }
    if ((norms.array() > 0.0).all() && Js.allFinite()) {
      const Eigen::BDCSVD<Eigen::MatrixXd> svd(Js, Eigen::ComputeThinV);
      const Eigen::VectorXd& sv = svd.singularValues();
      if (sv.minCoeff() > 1e-7 * sv.maxCoeff()) {
        const Eigen::MatrixXd W = norms.cwiseInverse().asDiagonal() * svd.matrixV() * sv.cwiseInverse().asDiagonal();
        const Eigen::MatrixXd Cs = W * W.transpose();
        Eigen::VectorXd d = Eigen::VectorXd::Ones(nf + nx);
        d.head(nf) = map.scale();
        for (int a = 0; a < c; ++a)
          for (int b = 0; b < c; ++b) res.joint_covariance(cols[a], cols[b]) = s2 * d[cols[a]] * Cs(a, b) * d[cols[b]];
        covariance_ok = true;
      }
    }
  }
  if (!covariance_ok && !single_failed)
    res.warnings.push_back("the covariance could not be computed (the information matrix is singular to working "
                           "precision): no standard errors are given");
  res.covariance = res.joint_covariance.topLeftCorner(nf, nf);
  res.std = res.covariance.diagonal().cwiseSqrt();
  res.correlation = Eigen::MatrixXd::Constant(nf, nf, kNaN);
  for (int a = 0; a < nf; ++a)
    for (int b = 0; b < nf; ++b)
      if (covariance_ok && res.excited[a] && res.excited[b])
        res.correlation(a, b) = a == b ? 1.0 : res.covariance(a, b) / (res.std[a] * res.std[b]);
  const Identifiability second = single_failed ? Identifiability{}
                                              : checkIdentifiability(map.names(), F, res.correlation, options);
  res.min_normalized_eigenvalue = second.min_normalized_eigenvalue;
  res.warnings.insert(res.warnings.end(), second.warnings.begin(), second.warnings.end());

  // ---- other warnings ----
  const Eigen::VectorXd lb = map.lowerBounds();
  for (int j = 0; j < nf; ++j)
    if (theta[j] <= lb[j] * (1.0 + 1e-9) + 1e-15)
      res.warnings.push_back(map.names()[j] + " ended at its lower bound (" + fmt(map.physical(lb)[j], "%.6g") +
                             "): the log asks for a non-physical value; its standard error is not meaningful");
  if (!res.converged && !single_failed)
    res.warnings.push_back("the fit did not converge (" + summary.message + "): the estimates are not final");
  {
    // An estimated noise level at the scale of the estimator's own integration error (RK4 at 2 ms:
    // ~1e-8 rad over 10 s on the default arm) means the channel is noise-free (a simulated log):
    // the fit then explains it to that error, and the standard errors treat that error, which is
    // not random, as noise.
    constexpr double kNoiseFree = 1e-7;
    std::vector<std::string> clean;
    if (res.sigma_q_estimated && sigma_q < kNoiseFree) clean.push_back("angles (" + fmt(sigma_q) + " rad)");
    if (res.sigma_qd_estimated && sigma_qd < kNoiseFree)
      clean.push_back("velocities (" + fmt(sigma_qd) + " rad/s)");
    if (!clean.empty())
      res.warnings.push_back("the residuals of the logged " + joinNames(clean) +
                             " are at the level of the estimator's own integration error: the log looks "
                             "noise-free there (simulated?); the estimates are as exact as that, but the standard "
                             "errors, which treat that error as noise, are too small to mean much");
  }
  if (!res.sigma_q_estimated && !robust) {
    const double chi = r.q.squaredNorm() / (sigma_q * sigma_q * r.q.size() * (1.0 - static_cast<double>(p) / m));
    if (chi > 2.0 || chi < 0.5)
      res.warnings.push_back("the angle residuals are " + fmt(std::sqrt(chi), "%.3g") +
                             " times --sigma-q: the given noise level (or the model) is off, and the standard "
                             "errors, which assume it, are too " + (chi > 1.0 ? "small" : "large"));
  }
  if (has_qd && !res.sigma_qd_estimated && !robust) {
    const double chi = r.qd.squaredNorm() / (sigma_qd * sigma_qd * r.qd.size() * (1.0 - static_cast<double>(p) / m));
    if (chi > 2.0 || chi < 0.5)
      res.warnings.push_back("the velocity residuals are " + fmt(std::sqrt(chi), "%.3g") +
                             " times --sigma-qd: the given noise level (or the model) is off, and the standard "
                             "errors, which assume it, are too " + (chi > 1.0 ? "small" : "large"));
  }

  // ---- results ----
  res.estimate = map.physical(theta);
  for (int j = 0; j < nf; ++j)
    if (!res.excited[j]) res.std[j] = kNaN;
  res.initial_state = x0;
  res.initial_state_std = res.joint_covariance.bottomRightCorner(nx, nx).diagonal().cwiseSqrt();
  const Eigen::VectorXd pfull = map.full(theta);
  res.densities = pfull.head(n);
  res.density_std = Eigen::VectorXd::Constant(n, kNaN);
  res.density_fitted.assign(static_cast<std::size_t>(n), false);
  if (spec.friction == FrictionFit::Shared) {
    res.friction = Eigen::VectorXd::Constant(1, pfull[n]);
  } else if (spec.friction == FrictionFit::PerJoint) {
    res.friction = pfull.tail(n);
  } else {
    res.friction = Eigen::Map<const Eigen::VectorXd>(model.friction.data(), static_cast<Eigen::Index>(model.friction.size()));
  }
  res.friction_std = Eigen::VectorXd::Constant(res.friction.size(), kNaN);
  res.friction_fitted.assign(static_cast<std::size_t>(res.friction.size()), false);
  int friction_index = 0;
  for (int j = 0; j < nf; ++j) {
    if (map.densityLink(j) >= 0) {
      res.density_std[map.densityLink(j)] = res.std[j];
      res.density_fitted[map.densityLink(j)] = true;
    } else {
      res.friction_std[friction_index] = res.std[j];
      res.friction_fitted[friction_index] = true;
      ++friction_index;
    }
  }
  res.jacobian_evaluations += static_cast<int>(single->simulations(true));
  res.model = model;
  for (int i = 0; i < n; ++i) res.model.links[i].density = res.densities[i];
  res.model.friction.assign(res.friction.data(), res.friction.data() + res.friction.size());
  res.solve_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return res;
}

}  // namespace armopt::identification
