// track(): reference, controller design, the nominal closed loop and the Monte Carlo batch; the
// summary JSON and the report of `armopt track`.
#include "armopt/control/track.hpp"

#include "armopt/control/controller.hpp"
#include "armopt/control/equilibrium_design.hpp"
#include "armopt/core/io.hpp"
#include "armopt/core/json.hpp"

#include <nlohmann/json.hpp>

#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

namespace armopt::control {
namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && lower(s.substr(s.size() - suffix.size())) == suffix;
}

void validate(const TrackOptions& o, int n) {
  if (!(o.rate > 0.0) || !std::isfinite(o.rate)) throw std::invalid_argument("--rate must be positive (Hz)");
  if (!(o.hold >= 0.0) || !std::isfinite(o.hold)) throw std::invalid_argument("--hold must be >= 0 (seconds)");
  if (!(o.sigma_q >= 0.0) || !(o.sigma_qd >= 0.0) || !std::isfinite(o.sigma_q) || !std::isfinite(o.sigma_qd))
    throw std::invalid_argument("--noise-q and --noise-qd must be >= 0 (rad, rad/s)");
  if (o.delay < 0) throw std::invalid_argument("--delay must be >= 0 (whole controller periods)");
  if (!(o.success_tolerance > 0.0) || !std::isfinite(o.success_tolerance))
    throw std::invalid_argument("--success-tol must be positive (rad)");
  if (o.monte_carlo < 0) throw std::invalid_argument("--monte-carlo must be >= 0 (plants)");
  if (o.threads < 0) throw std::invalid_argument("--threads must be >= 0 (0 = all cores)");
  if (o.monte_carlo == 0 && (o.spread || !o.from_fit.empty()))
    throw std::invalid_argument("--spread and --from-fit describe the Monte Carlo plants: give --monte-carlo N too");
  if (o.spread && !o.from_fit.empty())
    throw std::invalid_argument("--spread and --from-fit are alternatives: give one of them");
  if (o.sense == Sensing::Angles && o.controller == TrackController::OpenLoop)
    throw std::invalid_argument("--sense q feeds a controller the Kalman filter's estimate; the open loop measures "
                                "nothing: leave --sense out or choose another --controller");
  if (o.sense == Sensing::Angles && o.sigma_qd > 0.0)
    throw std::invalid_argument("--noise-qd is the velocity sensor's noise; with --sense q no velocity is measured: "
                                "leave --noise-qd out");
  if (o.sense != Sensing::Angles && (o.kalman_sigma_q || o.kalman_sigma_u))
    throw std::invalid_argument("--kalman-sigma-q and --kalman-sigma-u tune the Kalman filter of --sense q: give "
                                "--sense q too");
  const auto positive = [](const std::optional<double>& v, const char* name) {
    if (v && (!(*v > 0.0) || !std::isfinite(*v)))
      throw std::invalid_argument(std::string(name) + " must be positive (a standard deviation)");
  };
  positive(o.kalman_sigma_q, "--kalman-sigma-q");
  positive(o.kalman_sigma_u, "--kalman-sigma-u");
  const bool mpc = o.controller == TrackController::Mpc;
  const bool gains_used = o.controller == TrackController::Tvlqr || o.controller == TrackController::Lqr || mpc;
  if (!gains_used && (o.q_diagonal.size() || o.r_diagonal.size()))
    throw std::invalid_argument("--q and --r weigh the LQR and MPC designs: use them with --controller tvlqr, lqr or mpc");
  if (!mpc && (o.mpc_rate || o.horizon || o.mpc_iterations || o.mpc_budget))
    throw std::invalid_argument("--mpc-rate, --horizon, --mpc-budget and --mpc-iterations belong to --controller mpc");
  if (mpc && o.monte_carlo > 0 && o.threads > 1)
    throw std::invalid_argument("--threads " + std::to_string(o.threads) +
                                ": MPC runs its Monte Carlo plants serially (Ipopt with Debian's sequential MUMPS is "
                                "not thread-safe): give --threads 1 or leave it out");
  if (o.controller != TrackController::Tvlqr && o.qf_diagonal.size())
    throw std::invalid_argument("--qf is TVLQR's terminal weight: use it with --controller tvlqr");
  if (o.controller != TrackController::Pd && (o.kp.size() || o.kd.size()))
    throw std::invalid_argument("--kp and --kd are the PD gains: use them with --controller pd");
  if (o.export_gains && o.controller != TrackController::Tvlqr)
    throw std::invalid_argument("--gains-out exports TVLQR gains: use it with --controller tvlqr");
  // Sizes now, before any design (broadcastDiagonal names the option).
  if (o.q_diagonal.size()) broadcastDiagonal(o.q_diagonal, 2 * n, false, "--q");
  if (o.r_diagonal.size()) broadcastDiagonal(o.r_diagonal, n, true, "--r");
  if (o.qf_diagonal.size()) broadcastDiagonal(o.qf_diagonal, 2 * n, false, "--qf");
  if (o.kp.size()) broadcastDiagonal(o.kp, n, false, "--kp");
  if (o.kd.size()) broadcastDiagonal(o.kd, n, false, "--kd");
}

Eigen::MatrixXd diagonalOr(const Eigen::VectorXd& given, Eigen::Index size, bool positive, const char* what,
                           const Eigen::MatrixXd& fallback) {
  if (!given.size()) return fallback;
  return broadcastDiagonal(given, size, positive, what).asDiagonal();
}

MpcOptions mpcOptions(const TrackOptions& o, const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R) {
  MpcOptions m;
  if (o.mpc_rate) m.rate = *o.mpc_rate;
  if (o.horizon) m.horizon = *o.horizon;
  if (o.mpc_iterations) m.max_iterations = *o.mpc_iterations;
  if (o.mpc_budget) m.budget = *o.mpc_budget;
  m.Q = Q;
  m.R = R;
  return m;
}

std::unique_ptr<Controller> makeController(const TrackOptions& o, std::shared_ptr<const TrackingReference> ref,
                                           std::shared_ptr<const Tvlqr>& gains) {
  const int n = ref->nu();
  const Eigen::MatrixXd Q = diagonalOr(o.q_diagonal, 2 * n, false, "--q", defaultTrackingQ(n));
  const Eigen::MatrixXd R = diagonalOr(o.r_diagonal, n, true, "--r", defaultTrackingR(n));
  switch (o.controller) {
    case TrackController::Tvlqr: {
      TvlqrOptions t;
      t.Q = Q;
      t.R = R;
      if (o.qf_diagonal.size()) t.Qf = diagonalOr(o.qf_diagonal, 2 * n, false, "--qf", {});
      gains = std::make_shared<const Tvlqr>(designTvlqr(*ref, t));
      return std::make_unique<TvlqrController>(ref, gains);
    }
    case TrackController::Lqr:
      return std::make_unique<LqrController>(makeLqrController(ref, Q, R));
    case TrackController::Mpc:
      // Its first solve (MpcStats::prepare_seconds) is made by the run's reset().
      return makeMpcController(ref, mpcOptions(o, Q, R));
    case TrackController::OpenLoop:
      return std::make_unique<OpenLoopController>(ref);
    case TrackController::Pd: {
      const auto gain = [n](const Eigen::VectorXd& v, double fallback, const char* what) {
        return v.size() ? broadcastDiagonal(v, n, false, what) : Eigen::VectorXd::Constant(n, fallback);
      };
      return std::make_unique<JointPdController>(ref, gain(o.kp, TrackOptions::kDefaultKp, "--kp"),
                                                 gain(o.kd, TrackOptions::kDefaultKd, "--kd"));
    }
  }
  throw std::invalid_argument("track: unknown controller");
}

// --sense q: the filter along the reference's period-map Jacobians (TVLQR's own when it is the
// controller; otherwise a TVLQR design made for them, whose gains go unused) around `inner`.
std::unique_ptr<Controller> withKalmanFilter(const TrackOptions& o, TrackResult& result,
                                             std::unique_ptr<Controller> inner) {
  KalmanOptions k;
  if (o.kalman_sigma_q) k.sigma_q = *o.kalman_sigma_q;
  if (o.kalman_sigma_u) k.sigma_u = *o.kalman_sigma_u;
  const std::shared_ptr<const Tvlqr> along =
      result.gains ? result.gains : std::make_shared<const Tvlqr>(designTvlqr(*result.reference));
  auto filter = std::make_shared<const ReferenceKalman>(designReferenceKalman(*along, k));
  result.kalman = k;
  result.kalman_spectral_radius = filter->hold.estimator_eigenvalues.cwiseAbs().maxCoeff();
  return std::make_unique<KalmanController>(result.reference, std::move(filter), std::move(inner), o.delay);
}

std::string mpcReport(const MpcStats& m, const MpcOptions& o) {
  char line[512];
  std::string s;
  std::snprintf(line, sizeof line,
                "MPC                    %d re-solves at %g Hz (period %.1f ms), horizon %g s on %d intervals, %s "
                "budget, at most %d iterations\n  solve time             median %.2f ms, p95 %.2f ms, max %.2f ms "
                "against the %.1f ms period: %s\n",
                m.ticks, 1.0 / m.period, 1e3 * m.period, m.horizon, m.intervals, mpcBudgetName(o.budget).c_str(),
                o.max_iterations, 1e3 * m.seconds_median, 1e3 * m.seconds_p95, 1e3 * m.seconds_max, 1e3 * m.period,
                m.real_time ? "real time (p95 within the period)" : "NOT real time (p95 over the period)");
  s += line;
  std::snprintf(line, sizeof line,
                "  CPU time               median %.2f ms, p95 %.2f ms, max %.2f ms (the solve's own, without other "
                "processes)\n  iterations             median %g, p95 %g, max %d\n  overruns               %d "
                "(previous plan kept), failures %d; first solve %.1f ms, %d iterations (before the run)\n",
                1e3 * m.cpu_seconds_median, 1e3 * m.cpu_seconds_p95, 1e3 * m.cpu_seconds_max, m.iterations_median,
                m.iterations_p95, m.iterations_max, m.overruns, m.failures, 1e3 * m.prepare_seconds,
                m.prepare_iterations);
  return s + line;
}

nlohmann::json named(const std::vector<std::string>& names, const Eigen::VectorXd& v) {
  nlohmann::json j = nlohmann::json::object();
  for (std::size_t k = 0; k < names.size(); ++k) j[names[k]] = core::jsonNumber(v(static_cast<Eigen::Index>(k)));
  return j;
}

}  // namespace

TrackController parseTrackController(const std::string& name) {
  if (name == "tvlqr") return TrackController::Tvlqr;
  if (name == "lqr") return TrackController::Lqr;
  if (name == "open-loop") return TrackController::OpenLoop;
  if (name == "pd") return TrackController::Pd;
  if (name == "mpc") return TrackController::Mpc;
  throw std::invalid_argument("--controller: unknown controller \"" + name + "\" (use tvlqr, lqr, open-loop, pd or mpc)");
}

std::string trackControllerName(TrackController c) {
  switch (c) {
    case TrackController::Tvlqr: return "tvlqr";
    case TrackController::Lqr: return "lqr";
    case TrackController::OpenLoop: return "open-loop";
    case TrackController::Pd: return "pd";
    case TrackController::Mpc: return "mpc";
  }
  return "?";
}

MpcBudget parseMpcBudget(const std::string& name) {
  if (name == "wall-clock") return MpcBudget::WallClock;
  if (name == "iterations") return MpcBudget::Iterations;
  throw std::invalid_argument("--mpc-budget: \"" + name + "\" is neither wall-clock nor iterations");
}

Sensing parseSensing(const std::string& name) {
  if (name == "x") return Sensing::State;
  if (name == "q") return Sensing::Angles;
  throw std::invalid_argument("--sense: \"" + name + "\" is neither x (the whole state) nor q (angles only)");
}

PlantSpread parsePlantSpread(const std::string& text) {
  PlantSpread s{0.0, 0.0};
  bool any = false;
  std::string::size_type start = 0;
  while (start <= text.size()) {
    const auto comma = text.find(',', start);
    const std::string entry = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const auto eq = entry.find('=');
    const std::string key = entry.substr(0, eq);
    if (eq == std::string::npos || (key != "density" && key != "friction"))
      throw std::invalid_argument("--spread: \"" + entry +
                                  "\" is not density=S or friction=S (relative standard deviations, e.g. "
                                  "density=0.05,friction=0.2)");
    const double v = core::parseNumberList(entry.substr(eq + 1), "--spread " + key)[0];
    if (!(v >= 0.0)) throw std::invalid_argument("--spread " + key + " must be >= 0 (a relative standard deviation)");
    (key == "density" ? s.density : s.friction) = v;
    any = true;
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (!any) throw std::invalid_argument("--spread: give density=S and/or friction=S");
  return s;
}

void requireGainsPath(const std::string& path) {
  if (!endsWith(path, ".csv") && !endsWith(path, ".json"))
    throw std::invalid_argument("--gains-out " + path + ": name a .csv or a .json file (the format follows it)");
}

void writeTrackGains(const std::string& path, const TrackResult& result) {
  requireGainsPath(path);
  if (!result.gains) throw std::invalid_argument("--gains-out: this run has no TVLQR gains");
  if (endsWith(path, ".json"))
    writeTvlqrGainsJson(path, *result.gains);
  else
    writeTvlqrGainsCsv(path, *result.gains);
}

TrackResult track(const arm_optimal_control::ArmProblem& problem, const optimal_control::Trajectory& trajectory,
                  const dynamics::Model& plant, const TrackOptions& o) {
  const int n = problem.joints();
  if (plant.nq() != n)
    throw std::invalid_argument("--plant has " + std::to_string(plant.nq()) + " joints, the problem's arm " +
                                std::to_string(n) + ": give a plant of the same arm");
  validate(o, n);
  TrackResult result;
  result.controller = trackControllerName(o.controller);
  // The plants first: a bad fit file is refused before any design.
  std::optional<PlantDistribution> distribution;
  if (!o.from_fit.empty()) {
    distribution = PlantDistribution::fromFitFile(plant, o.from_fit);
    result.plant_source = o.from_fit;
  } else {
    result.spread = o.spread.value_or(PlantSpread{});
    distribution = PlantDistribution::fromSpread(plant, o.monte_carlo > 0 ? result.spread : PlantSpread{0.0, 0.0});
    if (o.monte_carlo > 0) result.plant_source = "spread";
  }
  result.parameter_names = distribution->names();
  result.nominal_parameters = distribution->mean();

  const auto start = std::chrono::steady_clock::now();
  ReferenceOptions ro;
  ro.rate = o.rate;
  result.reference = std::make_shared<const TrackingReference>(armReference(problem, trajectory, ro));
  std::shared_ptr<const Tvlqr> gains;
  std::unique_ptr<Controller> controller = makeController(o, result.reference, gains);
  result.gains = gains;
  result.sense = o.sense;
  if (o.sense == Sensing::Angles) controller = withKalmanFilter(o, result, std::move(controller));
  result.design_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

  ClosedLoopOptions c;
  c.hold = o.hold;
  c.sigma_q = o.sigma_q;
  c.sigma_qd = o.sigma_qd;
  c.delay = o.delay;
  c.seed = o.seed;
  c.success_tolerance = o.success_tolerance;
  result.nominal = simulateClosedLoop(distribution->nominal(), *result.reference, *controller, c);
  const Controller* core = controller.get();
  if (const auto* kalman = dynamic_cast<const KalmanController*>(core)) core = &kalman->inner();
  if (const auto* mpc = dynamic_cast<const MpcController*>(core)) {
    result.mpc = mpc->stats();
    result.mpc_options = mpc->options();
  }
  if (o.monte_carlo > 0) {
    MonteCarloOptions m;
    m.plants = o.monte_carlo;
    m.seed = o.seed;
    m.threads = o.threads;
    m.closed_loop = c;
    result.monte_carlo = runMonteCarlo(*distribution, *result.reference, *controller, m);
  }
  return result;
}

nlohmann::json trackSummaryJson(const TrackResult& r) {
  nlohmann::json j = closedLoopSummaryJson(r.nominal);
  j["design_seconds"] = r.design_seconds;
  j["plant"] = named(r.parameter_names, r.nominal_parameters);
  j["sense"] = r.sense == Sensing::Angles ? "q" : "x";
  if (r.kalman)
    j["kalman"] = {{"sigma_q", r.kalman->sigma_q},
                   {"sigma_u", r.kalman->sigma_u},
                   {"sigma_process_q", r.kalman->sigma_process_q},
                   {"sigma_process_qd", r.kalman->sigma_process_qd},
                   {"initial_sigma_q", r.kalman->initial_sigma_q},
                   {"initial_sigma_qd", r.kalman->initial_sigma_qd},
                   {"prediction_rtol", r.kalman->prediction.rtol},
                   {"hold_spectral_radius", r.kalman_spectral_radius}};
  if (r.mpc) j["mpc"] = mpcStatsJson(*r.mpc, r.mpc_options);
  if (r.monte_carlo) {
    nlohmann::json mc = monteCarloJson(*r.monte_carlo);
    for (const char* key : {"success_rate", "final_error_quantiles", "worst_plant"}) {
      j[key] = mc[key];
      mc.erase(key);
    }
    mc["source"] = r.plant_source == "spread" ? "spread" : "fit";
    if (r.plant_source == "spread")
      mc["spread"] = {{"density", r.spread.density}, {"friction", r.spread.friction}};
    else
      mc["fit"] = r.plant_source;
    j["monte_carlo"] = std::move(mc);
  }
  return j;
}

std::string trackReport(const TrackResult& r) {
  const ClosedLoopResult& c = r.nominal;
  std::ostringstream s;
  char line[256];
  std::snprintf(line, sizeof line, "%s at %g Hz, %d ticks (trajectory %.3f s, hold %.3f s), design %.1f ms\n",
                c.controller.c_str(), 1.0 / c.period, c.log.samples(), c.duration, c.hold, r.design_seconds * 1e3);
  s << line;
  if (c.sigma_q > 0.0 || c.sigma_qd > 0.0 || c.delay > 0) {
    std::snprintf(line, sizeof line, "sensor noise sigma_q %g rad, sigma_qd %g rad/s, delay %d periods, seed %llu\n",
                  c.sigma_q, c.sigma_qd, c.delay, static_cast<unsigned long long>(c.seed));
    s << line;
  }
  if (r.kalman) {
    std::snprintf(line, sizeof line,
                  "sensing: angles only; velocities from a Kalman filter (assumed sigma_q %g rad, torque noise "
                  "sigma_u %g N m; hold's estimator poles |z| <= %.4f)\n",
                  r.kalman->sigma_q, r.kalman->sigma_u, r.kalman_spectral_radius);
    s << line;
  }
  s << "plant:";
  for (std::size_t k = 0; k < r.parameter_names.size(); ++k)
    s << ' ' << r.parameter_names[k] << ' ' << r.nominal_parameters(static_cast<Eigen::Index>(k));
  s << '\n';
  std::snprintf(line, sizeof line,
                "trajectory end error   %.4e rad\nfinal error            %.4e rad (qd %.3e rad/s) after the hold\n"
                "max tracking error     %.4e rad\nsaturated              %.1f %% of ticks\neffort                 %.4g "
                "N^2 m^2 s\n",
                c.trajectory_end_error, c.final_error, c.final_error_qd, c.max_tracking_error,
                100.0 * c.saturated_fraction, c.effort);
  s << line;
  s << "peak joint force       " << c.peak_joint_force.transpose() << " N\n";
  s << "peak joint torque      " << c.peak_joint_torque.transpose() << " N m"
    << (c.loads_within_limits ? " (within the problem's limits)" : " (OVER the problem's limits)") << '\n';
  std::snprintf(line, sizeof line, "success                %s (final error <= %g rad)\n", c.success ? "yes" : "no",
                c.success_tolerance);
  s << line;
  if (r.mpc) s << mpcReport(*r.mpc, r.mpc_options);
  if (r.monte_carlo) {
    const MonteCarloResult& m = *r.monte_carlo;
    std::snprintf(line, sizeof line,
                  "Monte Carlo: %zu plants (%s), seed %llu, %d threads, %.2f s\n  success rate %.1f %% (%d)\n"
                  "  final error p50 %.4e  p95 %.4e  max %.4e rad\n",
                  m.plants.size(), r.plant_source.c_str(), static_cast<unsigned long long>(m.seed), m.threads,
                  m.seconds, 100.0 * m.success_rate, m.successes, m.final_error_quantiles.p50,
                  m.final_error_quantiles.p95, m.final_error_quantiles.max);
    s << line;
    const MonteCarloPlant& w = m.plants[static_cast<std::size_t>(m.worst)];
    s << "  worst plant " << m.worst << ':';
    for (std::size_t k = 0; k < m.names.size(); ++k) s << ' ' << m.names[k] << ' ' << w.parameters(static_cast<Eigen::Index>(k));
    s << '\n';
    if (!w.failure.empty()) s << "  its run failed: " << w.failure << '\n';
    for (const std::string& note : m.notes) s << "  " << note << '\n';
  }
  return s.str();
}

}  // namespace armopt::control
