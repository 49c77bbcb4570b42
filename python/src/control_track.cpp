// Bindings of `armopt track` as one call (control/include/armopt/control/track.hpp), its MPC
// controller included, and of the Monte Carlo batches over plants (monte_carlo.hpp).
#include "common.hpp"

#include <nlohmann/json.hpp>

#include <cctype>

#include "armopt/arm_optimal_control/problem_file.hpp"
#include "armopt/arm_optimal_control/trajectory_file.hpp"
#include "armopt/control/closed_loop.hpp"
#include "armopt/control/controller.hpp"
#include "armopt/control/monte_carlo.hpp"
#include "armopt/control/reference.hpp"
#include "armopt/control/track.hpp"
#include "armopt/core/io.hpp"
#include "control.hpp"
#include "results.hpp"
#include "track_result.hpp"

namespace armopt::python {

namespace ac = armopt::control;
namespace aoc = armopt::arm_optimal_control;

namespace {

ac::PlantDistribution fromFit(const ModelHandle& model, py::handle fit) {
  if (py::isinstance<FitHandle>(fit)) {
    const FitHandle& f = fit.cast<const FitHandle&>();
    return ac::PlantDistribution::fromFit(*model.model, identification::fitToJson(f.fit, f.log, f.context));
  }
  if (py::isinstance<py::dict>(fit))
    return ac::PlantDistribution::fromFit(*model.model, nlohmann::json::parse(pythonToJsonText(fit)));
  return ac::PlantDistribution::fromFitFile(*model.model, pathArgument(fit, "fit"));
}

// A diagonal argument: None (the default), a number (broadcast by the library) or a vector.
Eigen::VectorXd diagonalArgument(py::handle v, const char* name) {
  if (v.is_none()) return {};
  if (isScalar(v)) return Eigen::VectorXd::Constant(1, v.cast<double>());
  return Vec(v, name).vector();
}

// The library names the command line's options in its messages (control/src/track.cpp:
// "--noise-q must be >= 0"); Python callers see their own keyword names instead.
std::string pythonOptionNames(const std::string& message) {
  static const std::pair<const char*, const char*> renamed[] = {
      {"noise-qd", "sigma_qd"}, {"noise-q", "sigma_q"}, {"success-tol", "success_tolerance"},
      {"gains-out", "write_gains"}, {"traj", "trajectory"}};
  std::string out;
  for (std::size_t i = 0; i < message.size();) {
    if (message.compare(i, 2, "--") == 0 && i + 2 < message.size() && std::islower(static_cast<unsigned char>(message[i + 2]))) {
      std::size_t j = i + 2;
      while (j < message.size() && (std::islower(static_cast<unsigned char>(message[j])) || message[j] == '-')) ++j;
      std::string name = message.substr(i + 2, j - i - 2);
      bool done = false;
      for (const auto& [cli, py] : renamed)
        if (name == cli) {
          name = py;
          done = true;
        }
      if (!done)
        for (char& c : name)
          if (c == '-') c = '_';
      out += name;
      i = j;
    } else {
      out += message[i++];
    }
  }
  return out;
}

// The plan of track_trajectory: an OptimizeResult (its problem and trajectory), or a problem (path,
// dict or JSON text) with its trajectory (a CSV path or an OptimizeResult).
std::pair<std::shared_ptr<const aoc::ArmProblem>, optimal_control::Trajectory> trackPlan(py::handle plan,
                                                                                        py::handle trajectory) {
  if (py::isinstance<OptimizeResult>(plan)) {
    if (!trajectory.is_none())
      throw py::value_error("trajectory: an OptimizeResult carries its trajectory; give trajectory=None");
    const OptimizeResult& r = plan.cast<const OptimizeResult&>();
    return {r.problem, r.report.result.trajectory};
  }
  auto problem = std::make_shared<const aoc::ArmProblem>(problemArgument(plan));
  if (trajectory.is_none()) throw py::value_error("trajectory: a problem needs its trajectory (a CSV path or an OptimizeResult)");
  if (py::isinstance<OptimizeResult>(trajectory))
    return {problem, trajectory.cast<const OptimizeResult&>().report.result.trajectory};
  return {problem, aoc::readTrajectory(pathArgument(trajectory, "trajectory"), problem->joints())};
}

std::optional<ac::PlantSpread> spreadArgument(py::handle spread) {
  if (spread.is_none()) return std::nullopt;
  if (py::isinstance<py::str>(spread)) return ac::parsePlantSpread(spread.cast<std::string>());
  if (!py::isinstance<py::dict>(spread))
    throw py::type_error("spread: expected a dict {\"density\": s, \"friction\": s} or \"density=s,friction=s\"");
  ac::PlantSpread s{0.0, 0.0};  // a key not given is not varied, as in "density=0.05"
  for (auto [k, v] : py::reinterpret_borrow<py::dict>(spread)) {
    const std::string key = py::str(k);
    if (key != "density" && key != "friction")
      throw py::value_error("spread: unknown key \"" + key + "\" (density, friction: relative standard deviations)");
    (key == "density" ? s.density : s.friction) = v.cast<double>();
  }
  return s;
}

py::tuple monteCarloState(const ac::MonteCarloResult& r) {
  py::list plants;
  for (const auto& p : r.plants)
    plants.append(py::make_tuple(p.parameters, p.noise_seed, p.trajectory_end_error, p.final_error, p.final_error_qd,
                                 p.max_tracking_error, p.saturated_fraction, p.success, p.failure));
  const auto& q = r.final_error_quantiles;
  return py::make_tuple(r.names, r.mean, plants, r.successes, r.success_rate, r.success_tolerance,
                        py::make_tuple(q.p50, q.p95, q.max), r.worst, r.seed, r.threads, r.seconds, r.notes);
}
ac::MonteCarloResult monteCarloFromState(const py::tuple& state) {
  const py::tuple t = pickleState(state, 12, "MonteCarloResult");
  ac::MonteCarloResult r;
  r.names = t[0].cast<std::vector<std::string>>();
  r.mean = t[1].cast<Eigen::VectorXd>();
  for (py::handle plant : t[2]) {
    const py::tuple v = pickleState(plant, 9, "MonteCarloResult (plant)");
    ac::MonteCarloPlant p;
    p.parameters = v[0].cast<Eigen::VectorXd>();
    p.noise_seed = v[1].cast<std::uint64_t>();
    p.trajectory_end_error = v[2].cast<double>();
    p.final_error = v[3].cast<double>();
    p.final_error_qd = v[4].cast<double>();
    p.max_tracking_error = v[5].cast<double>();
    p.saturated_fraction = v[6].cast<double>();
    p.success = v[7].cast<bool>();
    p.failure = v[8].cast<std::string>();
    r.plants.push_back(std::move(p));
  }
  r.successes = t[3].cast<int>();
  r.success_rate = t[4].cast<double>();
  r.success_tolerance = t[5].cast<double>();
  const py::tuple q = pickleState(t[6], 3, "MonteCarloResult (quantiles)");
  r.final_error_quantiles = {q[0].cast<double>(), q[1].cast<double>(), q[2].cast<double>()};
  r.worst = t[7].cast<int>();
  r.seed = t[8].cast<std::uint64_t>();
  r.threads = t[9].cast<int>();
  r.seconds = t[10].cast<double>();
  r.notes = t[11].cast<std::vector<std::string>>();
  return r;
}

// Plant distributions and Monte Carlo batches.
void bindMonteCarlo(py::module_& m) {
  py::class_<ac::PlantDistribution>(m, "PlantDistribution", "Plants around a model (densities, friction).")
      .def_static(
          "from_spread",
          [](const ModelHandle& h, double density, double friction) {
            return ac::PlantDistribution::fromSpread(*h.model, ac::PlantSpread{density, friction});
          },
          py::arg("model").none(false), py::arg("density") = 0.05, py::arg("friction") = 0.2,
          "Independent Gaussians: sigma = spread x nominal (relative), truncated to [0.5, 1.5] x nominal.")
      .def_static("from_fit", &fromFit, py::arg("model").none(false), py::arg("fit"),
                  "Around a fit (a Fit, its JSON dict or a fit file): the plants the identification cannot rule out.")
      .def_property_readonly("names", &ac::PlantDistribution::names)
      .def_property_readonly("mean", &ac::PlantDistribution::mean)
      .def_property_readonly("covariance", &ac::PlantDistribution::covariance)
      .def_property_readonly("notes", &ac::PlantDistribution::notes)
      .def(
          "plant", [](const ac::PlantDistribution& d, py::object p) {
            return std::make_shared<ModelHandle>(d.plant(Vec(p, "p", d.mean().size()).map()));
          },
          py::arg("p"), "The model with parameters p (names' order).");

  py::class_<ac::MonteCarloResult>(m, "MonteCarloResult", "A batch of closed loops over drawn plants.")
      .def_readonly("names", &ac::MonteCarloResult::names)
      .def_readonly("successes", &ac::MonteCarloResult::successes)
      .def_readonly("success_rate", &ac::MonteCarloResult::success_rate)
      .def_readonly("worst", &ac::MonteCarloResult::worst, "Index of the plant with the largest final error.")
      .def_readonly("seconds", &ac::MonteCarloResult::seconds)
      .def_property_readonly("parameters", [](const ac::MonteCarloResult& r) {
        Eigen::MatrixXd p(r.plants.size(), r.names.size());
        for (std::size_t i = 0; i < r.plants.size(); ++i) p.row(static_cast<Eigen::Index>(i)) = r.plants[i].parameters.transpose();
        return p;
      }, "plants x parameters drawn.")
      .def_property_readonly("final_error", [](const ac::MonteCarloResult& r) {
        Eigen::VectorXd e(r.plants.size());
        for (std::size_t i = 0; i < r.plants.size(); ++i) e[static_cast<Eigen::Index>(i)] = r.plants[i].final_error;
        return e;
      }, "Per plant (rad; inf where the run failed).")
      .def_property_readonly("success", [](const ac::MonteCarloResult& r) {
        std::vector<bool> s;
        for (const auto& p : r.plants) s.push_back(p.success);
        return s;
      })
      .def_property_readonly("json", [](const ac::MonteCarloResult& r) { return jsonToPython(ac::monteCarloJson(r)); })
      .def(py::pickle(&monteCarloState, &monteCarloFromState));

  m.def(
      "monte_carlo",
      [](const ac::PlantDistribution& dist, const ReferenceHandle& ref, py::object controller, int plants,
         std::uint64_t seed, int threads, py::object Q, py::object R, py::object kp, py::object kd, double hold,
         double sigma_q, double sigma_qd, int delay, double success_tolerance) {
        const int nx = ref.reference->nx(), nu = ref.reference->nu();
        const ControllerSpec spec = controllerSpec(controller, Q, R, kp, kd, nx, nu);
        ac::MonteCarloOptions o;
        o.plants = plants;
        o.seed = seed;
        o.threads = threads;
        o.closed_loop = closedLoopOptions(hold, sigma_q, sigma_qd, 0, delay, success_tolerance, py::none(), nx);
        py::gil_scoped_release release;
        const auto c = makeController(spec, ref.reference);
        return ac::runMonteCarlo(dist, *ref.reference, *c, o);
      },
      py::arg("distribution"), py::arg("reference").none(false), py::arg("controller") = "tvlqr",
      py::arg("plants") = 100, py::arg("seed") = 0, py::arg("threads") = 0, py::arg("Q") = py::none(),
      py::arg("R") = py::none(), py::arg("kp") = py::none(), py::arg("kd") = py::none(), py::arg("hold") = 1.0,
      py::arg("sigma_q") = 0.0, py::arg("sigma_qd") = 0.0, py::arg("delay") = 0, py::arg("success_tolerance") = 0.02,
      "Closed loops of `controller` (as track) on `plants` plants drawn from `distribution` (plant i from seed + i), "
      "on `threads` threads (0 = every core; the result does not depend on it). The GIL is released.");
}

// What track_trajectory returns.
void bindTrackResult(py::module_& m) {
  py::class_<TrackHandle, std::shared_ptr<TrackHandle>>(m, "TrackResult",
                                                        "The result of track_trajectory (what `armopt track` writes).")
      .def_property_readonly("controller", [](const TrackHandle& h) { return h.result.controller; })
      .def_property_readonly("success", [](const TrackHandle& h) { return h.result.nominal.success; },
                             "The nominal run's final error is within success_tolerance.")
      .def_property_readonly("nominal", [](const TrackHandle& h) -> const ac::ClosedLoopResult& { return h.result.nominal; },
                             "The run on the nominal plant (ClosedLoopResult; its log is `--out`).")
      .def_property_readonly(
          "gains",
          [](const TrackHandle& h) {
            return h.result.gains ? py::cast(std::const_pointer_cast<ac::Tvlqr>(h.result.gains)) : py::object(py::none());
          },
          "The TVLQR gains (Tvlqr; None for another controller).")
      .def_property_readonly(
          "monte_carlo",
          [](py::object self) {
            const TrackHandle& h = self.cast<const TrackHandle&>();
            return h.result.monte_carlo
                       ? py::cast(&*h.result.monte_carlo, py::return_value_policy::reference_internal, self)
                       : py::object(py::none());
          },
          "The batch (MonteCarloResult), None without monte_carlo.")
      .def_property_readonly(
          "reference",
          [](const TrackHandle& h) {
            auto r = std::make_shared<ReferenceHandle>();
            r->problem = h.problem;
            r->reference = h.result.reference;
            r->trajectory = h.trajectory;
            r->rate = h.rate;
            return r;
          },
          "The tracking reference at the rate (TrackingReference).")
      .def_property_readonly("plant_source", [](const TrackHandle& h) { return h.result.plant_source; },
                             "\"spread\" or the fit file's path (with Monte Carlo), else \"\".")
      .def_property_readonly("parameter_names", [](const TrackHandle& h) { return h.result.parameter_names; })
      .def_property_readonly("nominal_parameters", [](const TrackHandle& h) { return h.result.nominal_parameters; },
                             "The nominal plant's densities (kg/m^3) and friction (N m s/rad).")
      .def_property_readonly("design_seconds", [](const TrackHandle& h) { return h.result.design_seconds; },
                             "Wall time of the reference and the controller design (s).")
      .def_property_readonly(
          "mpc",
          [](const TrackHandle& h) {
            return h.result.mpc ? jsonToPython(ac::mpcStatsJson(*h.result.mpc, h.result.mpc_options)) : py::object(py::none());
          },
          "The nominal run's MPC re-solves as a dict, the summary's \"mpc\" object (docs/formats.md: seconds "
          "median / p95 / max, overruns, iterations, ...); None for another controller.")
      .def_property_readonly("summary", [](const TrackHandle& h) { return jsonToPython(ac::trackSummaryJson(h.result)); },
                             "The summary JSON of `armopt track --summary` as a dict.")
      .def("report", [](const TrackHandle& h) { return ac::trackReport(h.result); }, "The text `armopt track` prints.")
      .def(
          "to_csv", [](const TrackHandle& h, py::object p) { ac::writeClosedLoopLog(pathArgument(p, "path"), h.result.nominal.log); },
          py::arg("path"), "Writes the nominal run's log CSV (`--out`).")
      .def(
          "write_summary",
          [](const TrackHandle& h, py::object p) {
            core::writeFileAtomically(pathArgument(p, "path"), ac::trackSummaryJson(h.result).dump(2) + "\n");
          },
          py::arg("path"), "Writes the summary JSON (`--summary`).")
      .def(
          "write_gains",
          [](const TrackHandle& h, py::object p) {
            try {
              ac::writeTrackGains(pathArgument(p, "path"), h.result);
            } catch (const std::invalid_argument& e) {
              throw py::value_error(pythonOptionNames(e.what()));
            }
          },
          py::arg("path"), "Writes the TVLQR gains, CSV or JSON by the extension (`--gains-out`).")
      .def(py::pickle(&trackState, &trackFromState));  // results.inc
}

// `armopt track` as one call (track.hpp).
void bindTrack(py::module_& m) {
  const ac::TrackOptions d;
  m.def(
      "track_trajectory",
      [](py::object plan, py::object trajectory, py::object plant, const std::string& controller, double rate,
         double hold, py::object q, py::object r, py::object qf, py::object kp, py::object kd, double sigma_q,
         double sigma_qd, int delay, std::uint64_t seed, const std::string& sense, int monte_carlo, py::object spread,
         py::object from_fit, double success_tolerance, int threads, py::object kalman_sigma_q,
         py::object kalman_sigma_u, py::object mpc_rate, py::object horizon, py::object mpc_budget,
         py::object mpc_iterations) {
        auto out = std::make_shared<TrackHandle>();
        auto [problem, traj] = trackPlan(plan, trajectory);
        out->problem = problem;
        out->trajectory = traj;
        out->rate = rate;
        ModelPtr plant_model;
        if (py::isinstance<ModelHandle>(plant))
          plant_model = plant.cast<ModelPtr>();
        else if (!plant.is_none())
          plant_model = std::make_shared<ModelHandle>(dynamics::loadModel(pathArgument(plant, "plant")));
        ac::TrackOptions o;
        try {
          o.controller = ac::parseTrackController(controller);
          o.sense = ac::parseSensing(sense);
          o.spread = spreadArgument(spread);
          if (!mpc_budget.is_none()) o.mpc_budget = ac::parseMpcBudget(mpc_budget.cast<std::string>());
        } catch (const std::invalid_argument& e) {
          throw py::value_error(pythonOptionNames(e.what()));
        }
        o.rate = rate;
        o.hold = hold;
        o.q_diagonal = diagonalArgument(q, "q");
        o.r_diagonal = diagonalArgument(r, "r");
        o.qf_diagonal = diagonalArgument(qf, "qf");
        o.kp = diagonalArgument(kp, "kp");
        o.kd = diagonalArgument(kd, "kd");
        o.sigma_q = sigma_q;
        o.sigma_qd = sigma_qd;
        o.delay = delay;
        o.seed = seed;
        o.monte_carlo = monte_carlo;
        if (!from_fit.is_none()) o.from_fit = pathArgument(from_fit, "from_fit");
        o.success_tolerance = success_tolerance;
        o.threads = threads;
        if (!kalman_sigma_q.is_none()) o.kalman_sigma_q = kalman_sigma_q.cast<double>();
        if (!kalman_sigma_u.is_none()) o.kalman_sigma_u = kalman_sigma_u.cast<double>();
        if (!mpc_rate.is_none()) o.mpc_rate = mpc_rate.cast<double>();
        if (!horizon.is_none()) o.horizon = horizon.cast<double>();
        if (!mpc_iterations.is_none()) o.mpc_iterations = mpc_iterations.cast<int>();
        const dynamics::Model& p = plant_model ? *plant_model->model : problem->model;
        py::gil_scoped_release release;
        // MPC re-solves with Ipopt: serialised with optimize() (results.hpp, optimizeLock).
        std::unique_lock<SolverLock> lock(optimizeLock(), std::defer_lock);
        if (o.controller == ac::TrackController::Mpc) lock.lock();
        try {
          out->result = ac::track(*problem, traj, p, o);
        } catch (const std::invalid_argument& e) {
          throw py::value_error(pythonOptionNames(e.what()));
        }
        return out;
      },
      py::arg("plan"), py::arg("trajectory") = py::none(), py::arg("plant") = py::none(),
      py::arg("controller") = "tvlqr", py::arg("rate") = d.rate, py::arg("hold") = d.hold, py::arg("q") = py::none(),
      py::arg("r") = py::none(), py::arg("qf") = py::none(), py::arg("kp") = py::none(), py::arg("kd") = py::none(),
      py::arg("sigma_q") = d.sigma_q, py::arg("sigma_qd") = d.sigma_qd, py::arg("delay") = d.delay,
      py::arg("seed") = d.seed, py::arg("sense") = "x", py::arg("monte_carlo") = d.monte_carlo,
      py::arg("spread") = py::none(), py::arg("from_fit") = py::none(),
      py::arg("success_tolerance") = d.success_tolerance, py::arg("threads") = d.threads,
      py::arg("kalman_sigma_q") = py::none(), py::arg("kalman_sigma_u") = py::none(),
      py::arg("mpc_rate") = py::none(), py::arg("horizon") = py::none(), py::arg("mpc_budget") = py::none(),
      py::arg("mpc_iterations") = py::none(),
      R"(`armopt track` as one call (control::track): an optimized trajectory tracked on a plant.

plan: an OptimizeResult, or a problem (path, dict or JSON text, as optimize takes) with
trajectory its trajectory CSV (or an OptimizeResult). plant: a Model or a model file; None = the
problem's model. controller: "tvlqr" (designed along the reference, then the hold's LQR), "lqr",
"open-loop", "pd" or "mpc" (receding-horizon re-solves with Ipopt along the reference: mpc_rate
(Hz, default 20; rate a whole multiple of it), horizon (s, default 1, whole periods), mpc_budget
"wall-clock" (default) or "iterations" (reproducible: only the mpc_iterations cap, default 20,
ends a re-solve)). rate (Hz), hold (s after T); q, r, qf: diagonals of TVLQR's / LQR's per-step
weights (a number broadcasts; defaults 100 per angle, 1 per velocity, R = I, Qf = the hold's S);
kp (N m/rad), kd (N m s/rad): PD gains (default 50, 10); sigma_q (rad), sigma_qd (rad/s): sensor
noise, delay: whole periods, seed; sense: "x" (the state is measured) or "q" (the angles only:
the controller runs on a Kalman filter's estimate, kalman_sigma_q (rad, default 1e-3) and
kalman_sigma_u (N m, default 2) its assumed angle and torque noise; sigma_qd must stay 0);
monte_carlo: plants drawn after the nominal run from spread ({"density": s, "friction": s} or
"density=s,friction=s"; relative; default 5 %, 20 %) or from_fit (an identify fit JSON path),
plant i from seed + i on `threads` threads (0 = every core). Returns TrackResult: .summary is the
command's summary JSON, .report() its text, .to_csv / .write_summary / .write_gains its files.
Refusals raise ValueError naming the keyword. The GIL is released. Ipopt with Debian's
sequential MUMPS is not thread-safe: an MPC run holds the lock optimize() takes (MPC runs and
optimize calls in threads of one process take turns; use processes to run them side by side),
and its Monte Carlo plants run serially (threads must be 0 or 1).)");
}

}  // namespace

void bindControlTrack(py::module_& m) {
  bindMonteCarlo(m);
  bindTrackResult(m);
  bindTrack(m);
}

}  // namespace armopt::python
