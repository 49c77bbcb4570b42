// Bindings of trajectory optimization (optimal_control/arm/include/armopt/arm_optimal_control/
// optimize.hpp) and identification (identification/include/armopt/identification/estimator.hpp,
// fit_file.hpp, excite.hpp): optimize, identify, design_excitation; with results.inc, the pickled
// states of OptimizeResult, TrackingReference and TrackResult and armopt.ipopt_lock.
#include "common.hpp"

#include <glog/logging.h>
#include <nlohmann/json.hpp>

#include <filesystem>

#include "armopt/arm_optimal_control/optimize.hpp"
#include "armopt/arm_optimal_control/problem_file.hpp"
#include "armopt/arm_optimal_control/trajectory_file.hpp"
#include "armopt/core/io.hpp"
#include "armopt/core/joint_log.hpp"
#include "armopt/core/json_reader.hpp"
#include "armopt/dynamics/simulate.hpp"
#include "armopt/identification/estimator.hpp"
#include "armopt/identification/excite.hpp"
#include "armopt/identification/fit_file.hpp"
#include "armopt/identification/log.hpp"
#include "results.hpp"

namespace armopt::python {

namespace {

namespace aoc = armopt::arm_optimal_control;
namespace ai = armopt::identification;

}  // namespace

aoc::ArmProblem problemArgument(py::handle problem) {
  if (py::isinstance<py::dict>(problem))
    return aoc::problemFromJson(core::parseJsonText(pythonToJsonText(problem), "problem"), "problem",
                                std::filesystem::current_path().string());
  if (py::isinstance<py::str>(problem)) {
    const std::string s = py::cast<std::string>(problem);
    const auto first = s.find_first_not_of(" \t\r\n");
    if (first != std::string::npos && s[first] == '{')
      return aoc::problemFromJson(core::parseJsonText(s, "problem"), "problem",
                                  std::filesystem::current_path().string());
  }
  if (!isPathLike(problem))
    throw py::type_error("problem: expected a dict, JSON text or a path to a problem file, got " +
                         std::string(py::str(py::type::handle_of(problem).attr("__name__"))));
  return aoc::loadProblem(pathArgument(problem, "problem"));
}

namespace {

// Ipopt options from Python values: text as is, bool as yes/no, numbers in round-trip form.
std::vector<std::pair<std::string, std::string>> ipoptOptions(py::handle ipopt) {
  std::vector<std::pair<std::string, std::string>> out;
  if (ipopt.is_none()) return out;
  if (!py::isinstance<py::dict>(ipopt)) throw py::type_error("ipopt: expected a dict of option: value");
  for (auto [k, v] : py::reinterpret_borrow<py::dict>(ipopt)) {
    std::string value;
    if (py::isinstance<py::bool_>(v))
      value = v.cast<bool>() ? "yes" : "no";
    else if (py::isinstance<py::int_>(v))
      value = py::str(v);
    else if (py::isinstance<py::float_>(v))
      value = core::formatNumber(v.cast<double>());
    else if (py::isinstance<py::str>(v))
      value = v.cast<std::string>();
    else
      throw py::type_error("ipopt[" + std::string(py::str(k)) + "]: expected a str, int, float or bool");
    out.emplace_back(py::str(k), value);
  }
  return out;
}

ai::Log logArgument(py::handle log, int n, py::handle columns) {
  core::CsvOptions csv;
  if (!columns.is_none()) csv.columns = core::parseColumnMap(py::cast<std::string>(columns));
  if (isPathLike(log)) return ai::readLog(pathArgument(log, "log"), n, csv);
  if (py::isinstance<dynamics::SimulationLog>(log)) return ai::logFromSimulation(log.cast<const dynamics::SimulationLog&>());
  // Anything with t, q, u (and optionally qd) arrays: a dict or an object.
  auto get = [&](const char* key) -> py::object {
    if (py::isinstance<py::dict>(log)) {
      const auto d = py::reinterpret_borrow<py::dict>(log);
      return d.contains(key) ? py::object(d[key]) : py::object(py::none());
    }
    return py::hasattr(log, key) ? py::object(log.attr(key)) : py::object(py::none());
  };
  if (get("t").is_none() || get("q").is_none() || get("u").is_none())
    throw py::type_error("log: expected a CSV path, a SimulationLog, or a dict/object with t, q, u (and qd) arrays");
  // Checked as a file's table would be (sizes, at least two rows, increasing finite times, the span).
  core::JointLog l;
  const Vec t(get("t"), "log.t");
  l.t = t.vector();
  l.q = Mat(get("q"), "log.q", t.size(), n).matrix();
  l.u = Mat(get("u"), "log.u", t.size(), n).matrix();
  if (!get("qd").is_none()) l.qd = Mat(get("qd"), "log.qd", t.size(), n).matrix();
  else l.qd.resize(t.size(), 0);
  return ai::logFromTable(l.toTable("log"), n);
}

// A --fit list: "densities,friction" or a list of the same names.
std::string fitArgument(py::handle fit) {
  if (py::isinstance<py::str>(fit)) return fit.cast<std::string>();
  if (py::isinstance<py::list>(fit) || py::isinstance<py::tuple>(fit)) {
    std::string s;
    for (py::handle item : fit) s += (s.empty() ? "" : ",") + py::cast<std::string>(item);
    return s;
  }
  throw py::type_error("fit: expected \"densities,friction\" or a list of such names");
}

Eigen::MatrixXd boundsArgument(py::handle b, int n, const char* name) {
  if (b.is_none()) return {};
  if (isScalar(b)) {
    const double h = b.cast<double>();
    if (!(h > 0.0) || !std::isfinite(h)) throw py::value_error(std::string(name) + ": a symmetric bound must be > 0");
    Eigen::MatrixXd m(n, 2);
    m.col(0).setConstant(-h);
    m.col(1).setConstant(h);
    return m;
  }
  return Mat(b, name, n, 2).matrix();
}

// Pickled state of an excitation (common.hpp, pickleState): every field.
py::tuple excitationState(const ai::ExcitationResult& e) {
  return py::make_tuple(e.t, e.u, e.baseline_u, e.parameters, e.predicted_std, e.baseline_std, e.model_value,
                        py::make_tuple(e.log_det, e.baseline_log_det, e.max_velocity_ratio, e.baseline_scale),
                        py::make_tuple(e.evaluations, e.velocity_checks, e.starts, e.feasible, e.solve_seconds));
}
ai::ExcitationResult excitationFromState(const py::tuple& state) {
  const py::tuple t = pickleState(state, 9, "Excitation");
  ai::ExcitationResult e;
  e.t = t[0].cast<Eigen::VectorXd>();
  e.u = t[1].cast<Eigen::MatrixXd>();
  e.baseline_u = t[2].cast<Eigen::MatrixXd>();
  e.parameters = t[3].cast<std::vector<std::string>>();
  e.predicted_std = t[4].cast<Eigen::VectorXd>();
  e.baseline_std = t[5].cast<Eigen::VectorXd>();
  e.model_value = t[6].cast<Eigen::VectorXd>();
  const py::tuple figures = pickleState(t[7], 4, "Excitation (figures)");
  e.log_det = figures[0].cast<double>();
  e.baseline_log_det = figures[1].cast<double>();
  e.max_velocity_ratio = figures[2].cast<double>();
  e.baseline_scale = figures[3].cast<double>();
  const py::tuple work = pickleState(t[8], 5, "Excitation (work)");
  e.evaluations = work[0].cast<int>();
  e.velocity_checks = work[1].cast<int>();
  e.starts = work[2].cast<int>();
  e.feasible = work[3].cast<bool>();
  e.solve_seconds = work[4].cast<double>();
  return e;
}

// Pickled state of a fit (common.hpp, pickleState): every field of the result, the log and the
// context, so the JSON and the report of a copy are those of the original; the model as its JSON.
py::tuple diagnosticsState(const ai::ResidualDiagnostics& d) {
  py::list channels;
  for (const ai::ChannelDiagnostic& c : d.channels)
    channels.append(py::make_tuple(c.channel, c.whiteness.statistic, c.whiteness.lags, c.whiteness.p_value,
                                   c.noise_ratio, c.noise_p_value, c.tested, c.white));
  return py::make_tuple(channels, d.per_test_level, d.chi_square_q, d.chi_square_qd, d.chi_square_p_q,
                        d.chi_square_p_qd, d.warnings);
}
ai::ResidualDiagnostics diagnosticsFromState(py::handle state) {
  const py::tuple t = pickleState(state, 7, "Fit (diagnostics)");
  ai::ResidualDiagnostics d;
  for (py::handle h : t[0].cast<py::list>()) {
    const py::tuple c = pickleState(h, 8, "Fit (channel)");
    d.channels.push_back({c[0].cast<std::string>(), {c[1].cast<double>(), c[2].cast<int>(), c[3].cast<double>()},
                          c[4].cast<double>(), c[5].cast<double>(), c[6].cast<bool>(), c[7].cast<bool>()});
  }
  d.per_test_level = t[1].cast<double>();
  d.chi_square_q = t[2].cast<double>();
  d.chi_square_qd = t[3].cast<double>();
  d.chi_square_p_q = t[4].cast<double>();
  d.chi_square_p_qd = t[5].cast<double>();
  d.warnings = t[6].cast<std::vector<std::string>>();
  return d;
}

py::tuple fitState(const FitHandle& h) {
  const ai::FitResult& f = h.fit;
  const ai::Log& l = h.log;
  return py::make_tuple(
      py::make_tuple(f.parameters, f.estimate, f.std, f.model_value, f.start, f.covariance, f.correlation, f.excited),
      py::make_tuple(f.densities, f.density_std, f.friction, f.friction_std, f.density_fitted, f.friction_fitted),
      py::make_tuple(f.initial_state, f.initial_state_std, f.joint_covariance, f.warnings),
      diagnosticsState(f.diagnostics),
      py::make_tuple(f.rms_residual, f.rms_residual_qd, f.sigma_q, f.sigma_qd, f.sigma_q_estimated,
                     f.sigma_qd_estimated, f.residual_variance, f.min_normalized_eigenvalue),
      py::make_tuple(f.residuals, f.unknowns, f.segments, f.iterations, f.iterations_multiple_shooting,
                     f.iterations_single_shooting, f.jacobian_evaluations, f.converged, f.termination,
                     f.solve_seconds),
      dynamics::modelToJson(f.model).dump(), py::make_tuple(l.t, l.q, l.qd, l.u, l.source, l.lines),
      py::make_tuple(h.context.model, h.context.log, h.context.loss == ai::Loss::Huber ? "huber" : "squared"));
}
std::shared_ptr<FitHandle> fitFromState(const py::tuple& state) {
  const py::tuple t = pickleState(state, 9, "Fit");
  auto h = std::make_shared<FitHandle>();
  ai::FitResult& f = h->fit;
  const py::tuple a = pickleState(t[0], 8, "Fit (estimates)");
  f.parameters = a[0].cast<std::vector<std::string>>();
  f.estimate = a[1].cast<Eigen::VectorXd>();
  f.std = a[2].cast<Eigen::VectorXd>();
  f.model_value = a[3].cast<Eigen::VectorXd>();
  f.start = a[4].cast<Eigen::VectorXd>();
  f.covariance = a[5].cast<Eigen::MatrixXd>();
  f.correlation = a[6].cast<Eigen::MatrixXd>();
  f.excited = a[7].cast<std::vector<bool>>();
  const py::tuple b = pickleState(t[1], 6, "Fit (parameters)");
  f.densities = b[0].cast<Eigen::VectorXd>();
  f.density_std = b[1].cast<Eigen::VectorXd>();
  f.friction = b[2].cast<Eigen::VectorXd>();
  f.friction_std = b[3].cast<Eigen::VectorXd>();
  f.density_fitted = b[4].cast<std::vector<bool>>();
  f.friction_fitted = b[5].cast<std::vector<bool>>();
  const py::tuple c = pickleState(t[2], 4, "Fit (initial state)");
  f.initial_state = c[0].cast<Eigen::VectorXd>();
  f.initial_state_std = c[1].cast<Eigen::VectorXd>();
  f.joint_covariance = c[2].cast<Eigen::MatrixXd>();
  f.warnings = c[3].cast<std::vector<std::string>>();
  f.diagnostics = diagnosticsFromState(t[3]);
  const py::tuple e = pickleState(t[4], 8, "Fit (residuals)");
  f.rms_residual = e[0].cast<double>();
  f.rms_residual_qd = e[1].cast<double>();
  f.sigma_q = e[2].cast<double>();
  f.sigma_qd = e[3].cast<double>();
  f.sigma_q_estimated = e[4].cast<bool>();
  f.sigma_qd_estimated = e[5].cast<bool>();
  f.residual_variance = e[6].cast<double>();
  f.min_normalized_eigenvalue = e[7].cast<double>();
  const py::tuple w = pickleState(t[5], 10, "Fit (work)");
  f.residuals = w[0].cast<int>();
  f.unknowns = w[1].cast<int>();
  f.segments = w[2].cast<int>();
  f.iterations = w[3].cast<int>();
  f.iterations_multiple_shooting = w[4].cast<int>();
  f.iterations_single_shooting = w[5].cast<int>();
  f.jacobian_evaluations = w[6].cast<int>();
  f.converged = w[7].cast<bool>();
  f.termination = w[8].cast<std::string>();
  f.solve_seconds = w[9].cast<double>();
  f.model = dynamics::modelFromJson(core::parseJsonText(t[6].cast<std::string>(), "model"), "model");
  const py::tuple l = pickleState(t[7], 6, "Fit (log)");
  h->log.t = l[0].cast<Eigen::VectorXd>();
  h->log.q = l[1].cast<Eigen::MatrixXd>();
  h->log.qd = l[2].cast<Eigen::MatrixXd>();
  h->log.u = l[3].cast<Eigen::MatrixXd>();
  h->log.source = l[4].cast<std::string>();
  h->log.lines = l[5].cast<std::vector<int>>();
  const py::tuple x = pickleState(t[8], 3, "Fit (context)");
  h->context = ai::FitContext{x[0].cast<std::string>(), x[1].cast<std::string>(),
                              ai::lossFromString(x[2].cast<std::string>())};
  return h;
}

// optimize and its result.
void bindOptimize(py::module_& m) {
  py::class_<OptimizeResult, std::shared_ptr<OptimizeResult>>(m, "OptimizeResult",
                                                              "The result of optimize (the summary JSON as .summary).")
      .def_property_readonly("success", [](const OptimizeResult& r) { return r.report.result.success; },
                             "The solver succeeded (False: the CLI's exit 3; the last iterate is still here).")
      .def_property_readonly("status", [](const OptimizeResult& r) { return r.report.result.status; })
      .def_property_readonly("cost", [](const OptimizeResult& r) { return r.report.result.cost; })
      .def_property_readonly("iterations", [](const OptimizeResult& r) { return r.report.iterations; },
                             "Solver iterations over every start and refinement.")
      .def_property_readonly("local_error", [](const OptimizeResult& r) { return r.report.local_error; },
                             "Largest max-norm gap between a knot (or midpoint) and the replayed dynamics (rad, rad/s).")
      .def_property_readonly("tolerance_met", [](const OptimizeResult& r) { return r.report.tolerance_met; })
      .def_property_readonly("solve_seconds", [](const OptimizeResult& r) { return r.report.solve_seconds; },
                             "Wall time of the whole optimize (s).")
      .def_property_readonly("duration", [](const OptimizeResult& r) { return r.report.result.duration; }, "T (s).")
      .def_property_readonly("t", [](const OptimizeResult& r) { return r.report.result.trajectory.t; }, "Node times (s).")
      .def_property_readonly(
          "q", [](const OptimizeResult& r) {
            const auto& x = r.report.result.trajectory.x;
            return Eigen::MatrixXd(x.topRows(x.rows() / 2).transpose());
          }, "nodes x nq angles (rad).")
      .def_property_readonly(
          "qd", [](const OptimizeResult& r) {
            const auto& x = r.report.result.trajectory.x;
            return Eigen::MatrixXd(x.bottomRows(x.rows() / 2).transpose());
          }, "nodes x nq velocities (rad/s).")
      .def_property_readonly(
          "u", [](const OptimizeResult& r) { return Eigen::MatrixXd(r.report.result.trajectory.u.transpose()); },
          "nodes x nq torques (N m).")
      .def_property_readonly("node", [](const OptimizeResult& r) { return r.report.result.trajectory.node; },
                             "Per node: 0 knot, 1 Hermite-Simpson midpoint.")
      .def_property_readonly("summary", [](const OptimizeResult& r) { return jsonToPython(aoc::summaryJson(*r.problem, r.report)); },
                             "The summary JSON of docs/formats.md as a dict.")
      .def_property_readonly("warnings", [](const OptimizeResult& r) { return aoc::optimizeWarnings(*r.problem, r.report); })
      .def("report", [](const OptimizeResult& r) { return aoc::optimizeReportText(*r.problem, r.report); },
           "The text `armopt optimize` prints.")
      .def(
          "to_csv",
          [](const OptimizeResult& r, py::object path, bool duals) {
            const std::string p = pathArgument(path, "path");
            const auto& res = r.report.result;
            if (res.iterate == "none") throw py::value_error("the solver had no iterate of its own: no trajectory to write");
            aoc::writeTrajectory(p, res.trajectory, r.problem->joints());
            if (duals && res.lambda.size() == res.constraints && res.constraints > 0)
              aoc::writeDuals(aoc::dualsPathFor(p), r.report.method, r.report.mesh, res);
          },
          py::arg("path"), py::arg("duals") = true,
          "Writes the trajectory CSV (t, q.., qd.., u.., node) and, with duals (Ipopt), the multipliers beside it "
          "(PATH.duals.json) as `armopt optimize --out` does.")
      .def(
          "write_summary",
          [](const OptimizeResult& r, py::object path) {
            core::writeFileAtomically(pathArgument(path, "path"), aoc::summaryJson(*r.problem, r.report).dump(2) + "\n");
          },
          py::arg("path"), "Writes the summary JSON as `armopt optimize --summary`.")
      .def(py::pickle(&optimizeResultState, &optimizeResultFromState));  // results.inc

  m.def(
      "optimize",
      [](py::object problem, int starts, unsigned seed, int threads, py::object ipopt, py::object guess,
         int max_refinements, int print_level) {
        auto out = std::make_shared<OptimizeResult>();
        out->problem = std::make_shared<const aoc::ArmProblem>(problemArgument(problem));
        aoc::OptimizeOptions o;
        o.starts = starts;
        o.seed = seed;
        o.threads = threads;
        o.max_refinements = max_refinements;
        o.print_level = print_level;
        o.ipopt_options = ipoptOptions(ipopt);
        optimal_control::Trajectory g;
        std::optional<aoc::SavedDuals> duals;
        if (!guess.is_none()) {
          const std::string gp = pathArgument(guess, "guess");
          g = aoc::readTrajectory(gp, out->problem->joints());
          o.guess = &g;
          if (std::filesystem::exists(aoc::dualsPathFor(gp))) {
            duals = aoc::readDuals(aoc::dualsPathFor(gp));
            o.guess_duals = &*duals;
          }
        }
        py::gil_scoped_release release;
        const std::lock_guard<SolverLock> lock(optimizeLock());
        out->report = aoc::optimize(*out->problem, o);
        return out;
      },
      py::arg("problem"), py::arg("starts") = 1, py::arg("seed") = 0, py::arg("threads") = 1,
      py::arg("ipopt") = py::none(), py::arg("guess") = py::none(), py::arg("max_refinements") = 8,
      py::arg("print_level") = 0,
      R"(Solves a trajectory optimization problem, as `armopt optimize` (docs/formats.md, "Problem file").

problem: a dict or JSON text in the problem-file format (relative paths against the current
directory), or a path to a problem file (relative paths against its directory). starts: initial
guesses tried (the best successful one is kept); threads: starts solved at once, each in a forked
process (default 1: forking a multithreaded interpreter is risky; 0 = every core); seed: of the
perturbed starts; ipopt: extra Ipopt options {name: value}; guess: a trajectory CSV to start from
(its .duals.json beside it is used when it fits). A failed solve returns success == False. The
GIL is released; calls from several threads run one at a time, on armopt.ipopt_lock (Ipopt with
sequential MUMPS is not thread-safe). The result pickles.)");
}

// identify and its fit.
void bindIdentify(py::module_& m) {
  py::class_<FitHandle, std::shared_ptr<FitHandle>>(m, "Fit", "The result of identify (docs/formats.md, \"Fit JSON\").")
      .def_property_readonly("parameters", [](const FitHandle& f) { return f.fit.parameters; },
                             "Names of the fitted parameters (density<i> 1-based, friction or friction<i>).")
      .def_property_readonly("estimate", [](const FitHandle& f) { return f.fit.estimate; },
                             "Fitted values (kg/m^3, N m s/rad), in the order of parameters.")
      .def_property_readonly("std", [](const FitHandle& f) { return f.fit.std; }, "Standard errors (NaN: none).")
      .def_property_readonly("covariance", [](const FitHandle& f) { return f.fit.covariance; })
      .def_property_readonly("correlation", [](const FitHandle& f) { return f.fit.correlation; })
      .def_property_readonly("densities", [](const FitHandle& f) { return f.fit.densities; },
                             "Every link's density (kg/m^3), fitted or the model's.")
      .def_property_readonly("density_std", [](const FitHandle& f) { return f.fit.density_std; })
      .def_property_readonly("friction", [](const FitHandle& f) { return f.fit.friction; },
                             "Friction entries (N m s/rad), fitted or the model's.")
      .def_property_readonly("friction_std", [](const FitHandle& f) { return f.fit.friction_std; })
      .def_property_readonly("initial_state", [](const FitHandle& f) { return f.fit.initial_state; })
      .def_property_readonly("initial_state_std", [](const FitHandle& f) { return f.fit.initial_state_std; })
      .def_property_readonly("warnings", [](const FitHandle& f) { return f.fit.warnings; })
      .def_property_readonly("rms_residual", [](const FitHandle& f) { return f.fit.rms_residual; }, "rad.")
      .def_property_readonly("sigma_q", [](const FitHandle& f) { return f.fit.sigma_q; }, "rad (used).")
      .def_property_readonly("sigma_qd", [](const FitHandle& f) { return f.fit.sigma_qd; }, "rad/s (used).")
      .def_property_readonly("iterations", [](const FitHandle& f) { return f.fit.iterations; })
      .def_property_readonly("converged", [](const FitHandle& f) { return f.fit.converged; })
      .def_property_readonly("solve_seconds", [](const FitHandle& f) { return f.fit.solve_seconds; })
      .def_property_readonly("model", [](const FitHandle& f) { return std::make_shared<ModelHandle>(f.fit.model); },
                             "The model with the fitted values.")
      .def_property_readonly("json", [](const FitHandle& f) { return jsonToPython(ai::fitToJson(f.fit, f.log, f.context)); },
                             "The fit JSON as a dict.")
      .def("report", [](const FitHandle& f) { return ai::fitReport(f.fit, f.log, f.context); },
           "The table `armopt identify` prints.")
      .def(py::pickle(&fitState, &fitFromState))
      .def(
          "to_json", [](const FitHandle& f, py::object path) { ai::writeFitFile(pathArgument(path, "path"), f.fit, f.log, f.context); },
          py::arg("path"), "Writes the fit JSON (as `armopt identify --out`), whole or not at all.");

  m.def(
      "identify",
      [](const ModelHandle& h, py::object log, py::object fit, const std::string& loss, py::object sigma_q,
         py::object sigma_qd, py::object columns, bool velocities, int threads) {
        auto out = std::make_shared<FitHandle>();
        const dynamics::Model& model = *h.model;
        out->log = logArgument(log, model.nq(), columns);
        if (!velocities) out->log.qd.resize(out->log.samples(), 0);
        const ai::FitSpec spec = ai::FitSpec::parse(fitArgument(fit), model.nq());
        ai::EstimatorOptions o;
        o.loss = ai::lossFromString(loss);
        o.threads = threads;
        auto sigma = [](py::handle s, const char* name) {
          if (s.is_none()) return 0.0;
          const double v = s.cast<double>();
          if (!(v > 0.0) || !std::isfinite(v)) throw py::value_error(std::string(name) + ": must be > 0 (or None: estimated)");
          return v;
        };
        o.sigma_q = sigma(sigma_q, "sigma_q");
        o.sigma_qd = sigma(sigma_qd, "sigma_qd");
        if (o.sigma_qd > 0 && !out->log.hasVelocities()) throw py::value_error("sigma_qd: the log has no velocities");
        out->context = ai::FitContext{"", isPathLike(log) ? pathArgument(log, "log") : "", o.loss};
        FLAGS_minloglevel = google::GLOG_FATAL;  // as `armopt identify`: Ceres' log lines are not the report
        py::gil_scoped_release release;
        out->fit = ai::identify(model, out->log, spec, o);
        return out;
      },
      py::arg("model").none(false), py::arg("log"), py::arg("fit") = "friction,densities", py::arg("loss") = "squared",
      py::arg("sigma_q") = py::none(), py::arg("sigma_qd") = py::none(), py::arg("columns") = py::none(),
      py::arg("velocities") = true, py::arg("threads") = 1,
      R"(Estimates densities and friction from a log, as `armopt identify` (output error, Ceres).

log: a CSV path (t, q1..qn, [qd1..qdn,] u1..un; units in the header are converted), a SimulationLog,
or a dict/object with t (s), q (rad), u (N m) and optionally qd (rad/s) arrays. fit: "friction",
"friction:per-joint", "densities", "density1,density3", ...; loss: "squared" or "huber"; sigma_q
(rad), sigma_qd (rad/s): noise levels (None: estimated); columns: "t=time,u1=tau1" to map a lab's
names; velocities=False fits the angles alone. The model gives the start's geometry and the values not fitted. The GIL is released.)");
}

// design_excitation and its input.
void bindExcitation(py::module_& m) {
  py::class_<ai::ExcitationResult>(m, "Excitation", "The result of design_excitation (held torques to apply).")
      .def_readonly("t", &ai::ExcitationResult::t, "Sample times (s).")
      .def_readonly("u", &ai::ExcitationResult::u, "samples x nq torques (N m), each held to the next sample.")
      .def_readonly("baseline_u", &ai::ExcitationResult::baseline_u, "The plain sum-of-sines input.")
      .def_readonly("parameters", &ai::ExcitationResult::parameters)
      .def_readonly("predicted_std", &ai::ExcitationResult::predicted_std, "Physical units, initial state unknown.")
      .def_readonly("baseline_std", &ai::ExcitationResult::baseline_std)
      .def_readonly("model_value", &ai::ExcitationResult::model_value)
      .def_readonly("log_det", &ai::ExcitationResult::log_det)
      .def_readonly("baseline_log_det", &ai::ExcitationResult::baseline_log_det)
      .def_readonly("max_velocity_ratio", &ai::ExcitationResult::max_velocity_ratio)
      .def_readonly("feasible", &ai::ExcitationResult::feasible)
      .def_readonly("evaluations", &ai::ExcitationResult::evaluations)
      .def_readonly("solve_seconds", &ai::ExcitationResult::solve_seconds)
      .def(
          "to_csv",
          [](const ai::ExcitationResult& e, py::object path) {
            std::vector<std::string> names{"t"};
            core::appendColumnNames(names, "u", static_cast<int>(e.u.cols()));
            Eigen::MatrixXd table(e.t.size(), 1 + e.u.cols());
            table << e.t, e.u;
            core::writeCsv(pathArgument(path, "path"), names, table);
          },
          py::arg("path"), "Writes the inputs table (t, u1..un) of `armopt excite --out`.")
      .def(py::pickle(&excitationState, &excitationFromState));

  m.def(
      "design_excitation",
      [](const ModelHandle& h, double duration, double rate, py::object bounds_u, py::object bounds_qd, py::object x0,
         int harmonics, double base_frequency, int starts, int max_evaluations, double max_seconds,
         const std::string& criterion, double sigma_q, double sigma_qd, py::object fit, std::uint64_t seed) {
        const int n = h.model->nq();
        ai::ExcitationOptions e;
        e.duration = duration;
        e.rate = rate;
        e.bounds_u = boundsArgument(bounds_u, n, "bounds_u");
        e.bounds_qd = boundsArgument(bounds_qd, n, "bounds_qd");
        e.x0 = optionalVector(x0, "x0", 2 * n);
        if (harmonics < 1 || harmonics > 50) throw py::value_error("harmonics: must be in 1..50");
        if (starts < 1) throw py::value_error("starts: must be >= 1");
        if (max_evaluations < 1) throw py::value_error("max_evaluations: must be >= 1");
        e.harmonics = harmonics;
        e.base_frequency = base_frequency;
        e.starts = starts;
        e.max_evaluations = max_evaluations;
        e.max_seconds = max_seconds;
        e.criterion = ai::excitationCriterionFromString(criterion);
        e.sigma_q = sigma_q;
        e.sigma_qd = sigma_qd;
        e.fit = ai::FitSpec::parse(fitArgument(fit), n);
        e.seed = seed;
        py::gil_scoped_release release;
        return ai::designExcitation(*h.model, e);
      },
      py::arg("model").none(false), py::arg("duration") = 10.0, py::arg("rate") = 100.0,
      py::arg("bounds_u") = py::none(), py::arg("bounds_qd") = py::none(), py::arg("x0") = py::none(),
      py::arg("harmonics") = 3, py::arg("base_frequency") = 0.0, py::arg("starts") = 4,
      py::arg("max_evaluations") = 250, py::arg("max_seconds") = 0.0, py::arg("criterion") = "d",
      py::arg("sigma_q") = 1e-3, py::arg("sigma_qd") = 0.0, py::arg("fit") = "friction,densities",
      py::arg("seed") = 0,
      R"(Designs an excitation input, as `armopt excite`: a Fourier series per joint held at `rate` Hz
for `duration` s that minimises the predicted uncertainty of the fitted parameters (criterion "d":
log det, "a": trace). bounds_u (N m), bounds_qd (rad/s): a number b (= +-b) or an nq x 2 array of
[lo, hi]; defaults +-10 N m and +-2 pi rad/s. x0: the start (default at rest, hanging). sigma_q
(rad), sigma_qd (rad/s; 0 = angles only): the experiment's noise. The GIL is released.)");
}

}  // namespace

void bindPlanning(py::module_& m) {
  bindOptimize(m);
  bindIdentify(m);
  bindExcitation(m);
}

}  // namespace armopt::python

// The pickled states of the results that carry a problem, and the Ipopt lock (results.hpp).
#include "results.inc"  // NOLINT(build/include): part of this unit, see its first lines
