// Bindings of armopt::control (control/include/armopt/control/*.hpp): LQR at an equilibrium and
// for (A, B), the tracking reference, TVLQR design, closed-loop runs and Monte Carlo over plants,
// the Riccati and Lyapunov solvers, the period map, the region of attraction and `armopt track`
// as one call (track.hpp), its MPC controller included.
#include "common.hpp"

#include <nlohmann/json.hpp>

#include <cctype>
#include <limits>

#include "armopt/arm_optimal_control/arm_dynamics.hpp"
#include "armopt/arm_optimal_control/trajectory_file.hpp"
#include "armopt/control/closed_loop.hpp"
#include "armopt/control/controller.hpp"
#include "armopt/control/equilibrium_design.hpp"
#include "armopt/control/lqr.hpp"
#include "armopt/control/monte_carlo.hpp"
#include "armopt/control/period_map.hpp"
#include "armopt/control/reference.hpp"
#include "armopt/control/region_of_attraction.hpp"
#include "armopt/control/riccati.hpp"
#include "armopt/control/track.hpp"
#include "armopt/control/tvlqr.hpp"
#include "armopt/core/io.hpp"
#include "results.hpp"
#include "track_result.hpp"

namespace armopt::python {

namespace {

namespace ac = armopt::control;
namespace aoc = armopt::arm_optimal_control;
using ReferencePtr = std::shared_ptr<const ac::TrackingReference>;
using TvlqrPtr = std::shared_ptr<ac::Tvlqr>;  // the holder of the Python object (immutable there)

// Matrices per tick as one (count, rows, cols) array.
py::array_t<double> stack(const std::vector<Eigen::MatrixXd>& ms) {
  const py::ssize_t rows = ms.empty() ? 0 : ms[0].rows(), cols = ms.empty() ? 0 : ms[0].cols();
  py::array_t<double> a({static_cast<py::ssize_t>(ms.size()), rows, cols});
  auto v = a.mutable_unchecked<3>();
  for (py::ssize_t k = 0; k < static_cast<py::ssize_t>(ms.size()); ++k)
    for (py::ssize_t i = 0; i < rows; ++i)
      for (py::ssize_t j = 0; j < cols; ++j) v(k, i, j) = ms[k](i, j);
  return a;
}

// What the controller argument of track / monte_carlo asks for, converted while the GIL is held.
struct ControllerSpec {
  std::string kind = "tvlqr";
  TvlqrPtr gains;
  Eigen::MatrixXd Q, R;
  Eigen::VectorXd kp, kd;
  py::handle callback;  // borrowed from the caller's argument, alive for the call
};

ControllerSpec controllerSpec(py::handle controller, py::handle Q, py::handle R, py::handle kp, py::handle kd, int nx,
                              int nu) {
  ControllerSpec s;
  s.Q = optionalMatrix(Q, "Q", nx, nx);
  s.R = optionalMatrix(R, "R", nu, nu);
  if (py::isinstance<py::str>(controller)) {
    s.kind = controller.cast<std::string>();
    if (s.kind != "tvlqr" && s.kind != "lqr" && s.kind != "pd" && s.kind != "open-loop")
      throw py::value_error("controller: expected \"tvlqr\", \"lqr\", \"pd\", \"open-loop\", a Tvlqr or a callable, got \"" +
                            s.kind + "\"");
    if (s.kind == "pd") {
      if (kp.is_none() || kd.is_none()) throw py::value_error("controller \"pd\" needs kp and kd (N m/rad, N m s/rad)");
      s.kp = Vec(kp, "kp", nu).vector();
      s.kd = Vec(kd, "kd", nu).vector();
    }
  } else if (py::isinstance<ac::Tvlqr>(controller)) {
    s.kind = "gains";
    s.gains = controller.cast<TvlqrPtr>();
  } else if (PyCallable_Check(controller.ptr())) {
    s.kind = "callback";
    s.callback = controller;
  } else {
    throw py::type_error("controller: expected a name, a Tvlqr or a callable u = f(t, x)");
  }
  return s;
}

// Builds the controller (a TVLQR design when asked: call without the GIL).
std::unique_ptr<ac::Controller> makeController(const ControllerSpec& s, const ReferencePtr& ref) {
  if (s.kind == "tvlqr") {
    ac::TvlqrOptions o;
    o.Q = s.Q;
    o.R = s.R;
    return ac::makeTvlqrController(ref, o);
  }
  if (s.kind == "gains") return std::make_unique<ac::TvlqrController>(ref, s.gains);
  if (s.kind == "lqr") return std::make_unique<ac::LqrController>(ac::makeLqrController(ref, s.Q, s.R));
  if (s.kind == "pd") return std::make_unique<ac::JointPdController>(ref, s.kp, s.kd);
  if (s.kind == "open-loop") return std::make_unique<ac::OpenLoopController>(ref);
  const py::handle f = s.callback;
  const int nu = ref->nu();
  return std::make_unique<ac::CallbackController>(
      [f, nu](double t, const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> u) {
        py::gil_scoped_acquire gil;
        const py::object r = f(t, copyVector(x));
        u = Vec(r, "controller(t, x) (the torques)", nu).map();
      },
      ref->period(), ref->nx(), nu);
}

ac::ClosedLoopOptions closedLoopOptions(double hold, double sigma_q, double sigma_qd, std::uint64_t seed, int delay,
                                        double success_tolerance, py::handle initial_state, int nx) {
  ac::ClosedLoopOptions o;
  o.hold = hold;
  o.sigma_q = sigma_q;
  o.sigma_qd = sigma_qd;
  o.seed = seed;
  o.delay = delay;
  o.success_tolerance = success_tolerance;
  if (!initial_state.is_none()) o.initial_state = Vec(initial_state, "initial_state", nx).vector();
  return o;
}

ac::PlantDistribution fromFit(const ModelHandle& model, py::handle fit) {
  if (py::isinstance<FitHandle>(fit)) {
    const FitHandle& f = fit.cast<const FitHandle&>();
    return ac::PlantDistribution::fromFit(*model.model, identification::fitToJson(f.fit, f.log, f.context));
  }
  if (py::isinstance<py::dict>(fit))
    return ac::PlantDistribution::fromFit(*model.model, nlohmann::json::parse(pythonToJsonText(fit)));
  return ac::PlantDistribution::fromFitFile(*model.model, pathArgument(fit, "fit"));
}

// A square matrix argument: a (r, c) array with r != c is refused naming the shape.
Mat squareMatrix(py::handle obj, const char* name) {
  const Mat a(obj, name);
  if (a.rows() != a.cols()) return Mat(obj, name, a.rows(), a.rows());  // raises, naming the shape
  return a;
}

// (A, B, Q, R) of a Riccati equation, checked against each other's sizes.
struct LinearQuadratic {
  Eigen::MatrixXd A, B, Q, R;
};
LinearQuadratic linearQuadratic(py::handle A, py::handle B, py::handle Q, py::handle R) {
  const Mat a = squareMatrix(A, "A");
  const Mat b(B, "B", a.rows()), q(Q, "Q", a.rows(), a.rows()), r(R, "R", b.cols(), b.cols());
  return {a.matrix(), b.matrix(), q.matrix(), r.matrix()};
}

// The options every Riccati solver shares, from the keyword arguments.
void riccatiOptions(ac::RiccatiOptions& o, double rank_tolerance, double symmetry_tolerance,
                    double convergence_tolerance, int max_iterations, py::handle initial_gain, const LinearQuadratic& s) {
  o.rank_tolerance = rank_tolerance;
  o.symmetry_tolerance = symmetry_tolerance;
  o.convergence_tolerance = convergence_tolerance;
  if (max_iterations < 1) throw py::value_error("max_iterations: must be >= 1");
  o.max_iterations = max_iterations;
  if (!initial_gain.is_none()) o.initial_gain = Mat(initial_gain, "initial_gain", s.B.cols(), s.A.rows()).matrix();
}

// The arm's period map with the model and the dynamics it refers to kept alive (PeriodMap keeps a
// reference to its dynamics, ArmDynamics one to its model).
struct PeriodMapHandle {
  PeriodMapHandle(ModelPtr m, const ac::PeriodMapOptions& o)
      : model(std::move(m)), options(o), dynamics(*model->model), map(dynamics, o) {}
  ModelPtr model;
  ac::PeriodMapOptions options;  // as made (for pickling)
  aoc::ArmDynamics dynamics;
  ac::PeriodMap map;
};

// RegionOfAttractionOptions from an options object (None: the defaults) and keyword arguments
// naming its fields (an unknown name is refused, not ignored).
ac::RegionOfAttractionOptions roaOptions(py::handle options, const py::kwargs& fields) {
  py::object o = options.is_none() ? py::cast(ac::RegionOfAttractionOptions{})
                                   : py::cast(options.cast<ac::RegionOfAttractionOptions>());
  for (auto [k, v] : fields) {
    if (!py::hasattr(o, k)) throw py::type_error("unexpected keyword argument '" + std::string(py::str(k)) + "'");
    py::setattr(o, k, v);
  }
  return o.cast<ac::RegionOfAttractionOptions>();
}

// The saturation of a region-of-attraction run: None = the design's (+-inf where it had none), a
// number U = +-U, or nq x 2 [lo, hi] (N m).
std::pair<Eigen::VectorXd, Eigen::VectorXd> saturation(const ac::EquilibriumDesign& d, py::handle bounds_u) {
  const Eigen::Index n = d.lqr.u_equilibrium.size();
  if (bounds_u.is_none()) {
    if (d.u_min.size() == n && d.u_max.size() == n) return {d.u_min, d.u_max};
    const double inf = std::numeric_limits<double>::infinity();
    return {Eigen::VectorXd::Constant(n, -inf), Eigen::VectorXd::Constant(n, inf)};
  }
  if (isScalar(bounds_u)) {
    const double u = bounds_u.cast<double>();
    return {Eigen::VectorXd::Constant(n, -u), Eigen::VectorXd::Constant(n, u)};
  }
  const Mat b(bounds_u, "bounds_u", n, 2);
  return {b.map().col(0), b.map().col(1)};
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

// Pickled states (common.hpp, pickleState): every field, so that a round trip is exact.
py::tuple equilibriumLqrState(const ac::EquilibriumLqr& l) {
  return py::make_tuple(l.x_equilibrium, l.u_equilibrium, l.period, l.A, l.B, l.A_d, l.B_d, l.K, l.S,
                        l.closed_loop_eigenvalues, l.riccati_residual);
}
ac::EquilibriumLqr equilibriumLqrFromState(py::handle state) {
  const py::tuple t = pickleState(state, 11, "EquilibriumLqr");
  ac::EquilibriumLqr l;
  l.x_equilibrium = t[0].cast<Eigen::VectorXd>();
  l.u_equilibrium = t[1].cast<Eigen::VectorXd>();
  l.period = t[2].cast<double>();
  l.A = t[3].cast<Eigen::MatrixXd>();
  l.B = t[4].cast<Eigen::MatrixXd>();
  l.A_d = t[5].cast<Eigen::MatrixXd>();
  l.B_d = t[6].cast<Eigen::MatrixXd>();
  l.K = t[7].cast<Eigen::MatrixXd>();
  l.S = t[8].cast<Eigen::MatrixXd>();
  l.closed_loop_eigenvalues = t[9].cast<Eigen::VectorXcd>();
  l.riccati_residual = t[10].cast<double>();
  return l;
}

py::tuple roaOptionsState(const ac::RegionOfAttractionOptions& o) {
  return py::make_tuple(o.samples, o.success_fraction, o.horizon, o.convergence_tolerance, o.max_radius,
                        o.radius_tolerance, o.seed, o.threads, dopri5State(o.integrator));
}
ac::RegionOfAttractionOptions roaOptionsFromState(py::handle state) {
  const py::tuple t = pickleState(state, 9, "RegionOfAttractionOptions");
  ac::RegionOfAttractionOptions o;
  o.samples = t[0].cast<int>();
  o.success_fraction = t[1].cast<double>();
  o.horizon = t[2].cast<double>();
  o.convergence_tolerance = t[3].cast<double>();
  o.max_radius = t[4].cast<double>();
  o.radius_tolerance = t[5].cast<double>();
  o.seed = t[6].cast<std::uint64_t>();
  o.threads = t[7].cast<int>();
  o.integrator = dopri5FromState(t[8]);
  return o;
}

py::tuple roaState(const ac::RegionOfAttractionResult& r) {
  py::list trials;
  for (const auto& t : r.trials) trials.append(py::make_tuple(t.radius, t.converged, t.fraction));
  return py::make_tuple(r.radius, r.fraction, r.failed_radius, r.failed_fraction, r.reached_max_radius, trials,
                        r.simulations, r.evaluations);
}
ac::RegionOfAttractionResult roaFromState(py::handle state) {
  const py::tuple t = pickleState(state, 8, "RegionOfAttraction");
  ac::RegionOfAttractionResult r;
  r.radius = t[0].cast<double>();
  r.fraction = t[1].cast<double>();
  r.failed_radius = t[2].cast<double>();
  r.failed_fraction = t[3].cast<double>();
  r.reached_max_radius = t[4].cast<bool>();
  for (py::handle trial : t[5]) {
    const auto v = trial.cast<py::tuple>();
    r.trials.push_back({v[0].cast<double>(), v[1].cast<int>(), v[2].cast<double>()});
  }
  r.simulations = t[6].cast<long>();
  r.evaluations = t[7].cast<long>();
  return r;
}

py::tuple designState(const ac::EquilibriumDesign& d) {
  return py::make_tuple(equilibriumLqrState(d.lqr), d.Q, d.R, d.u_min, d.u_max,
                        d.region_of_attraction ? py::object(roaState(*d.region_of_attraction)) : py::object(py::none()),
                        roaOptionsState(d.region_of_attraction_options));
}
ac::EquilibriumDesign designFromState(const py::tuple& state) {
  const py::tuple t = pickleState(state, 7, "LqrDesign");
  ac::EquilibriumDesign d;
  d.lqr = equilibriumLqrFromState(t[0]);
  d.Q = t[1].cast<Eigen::MatrixXd>();
  d.R = t[2].cast<Eigen::MatrixXd>();
  d.u_min = t[3].cast<Eigen::VectorXd>();
  d.u_max = t[4].cast<Eigen::VectorXd>();
  if (!t[5].is_none()) d.region_of_attraction = roaFromState(t[5]);
  d.region_of_attraction_options = roaOptionsFromState(t[6]);
  return d;
}

py::tuple tvlqrState(const ac::Tvlqr& g) {
  return py::make_tuple(g.period, g.t, g.x_ref, g.u_ff, g.A, g.B, g.K, g.S, g.hold_defect, g.Q, g.R, g.Qf,
                        equilibriumLqrState(g.hold), g.design_seconds, g.integrator_evaluations);
}
TvlqrPtr tvlqrFromState(const py::tuple& state) {
  const py::tuple t = pickleState(state, 15, "Tvlqr");
  auto g = std::make_shared<ac::Tvlqr>();
  g->period = t[0].cast<double>();
  g->t = t[1].cast<Eigen::VectorXd>();
  g->x_ref = t[2].cast<Eigen::MatrixXd>();
  g->u_ff = t[3].cast<Eigen::MatrixXd>();
  g->A = t[4].cast<std::vector<Eigen::MatrixXd>>();
  g->B = t[5].cast<std::vector<Eigen::MatrixXd>>();
  g->K = t[6].cast<std::vector<Eigen::MatrixXd>>();
  g->S = t[7].cast<std::vector<Eigen::MatrixXd>>();
  g->hold_defect = t[8].cast<Eigen::VectorXd>();
  g->Q = t[9].cast<Eigen::MatrixXd>();
  g->R = t[10].cast<Eigen::MatrixXd>();
  g->Qf = t[11].cast<Eigen::MatrixXd>();
  g->hold = equilibriumLqrFromState(t[12]);
  g->design_seconds = t[13].cast<double>();
  g->integrator_evaluations = t[14].cast<long>();
  return g;
}

py::tuple closedLoopLogState(const ac::ClosedLoopLog& l) {
  return py::make_tuple(l.t, l.q, l.qd, l.u, l.q_ref, l.qd_ref, l.u_ff, l.q_meas, l.qd_meas);
}
ac::ClosedLoopLog closedLoopLogFromState(py::handle state) {
  const py::tuple t = pickleState(state, 9, "ClosedLoopLog");
  ac::ClosedLoopLog l;
  l.t = t[0].cast<Eigen::VectorXd>();
  Eigen::MatrixXd* columns[] = {&l.q, &l.qd, &l.u, &l.q_ref, &l.qd_ref, &l.u_ff, &l.q_meas, &l.qd_meas};
  for (int i = 0; i < 8; ++i) *columns[i] = t[i + 1].cast<Eigen::MatrixXd>();
  return l;
}

py::tuple closedLoopState(const ac::ClosedLoopResult& r) {
  return py::make_tuple(r.controller, closedLoopLogState(r.log),
                        py::make_tuple(r.duration, r.hold, r.period, r.delay, r.sigma_q, r.sigma_qd, r.seed),
                        py::make_tuple(r.trajectory_end_error, r.final_error, r.final_error_qd, r.max_tracking_error,
                                       r.saturated_fraction, r.effort, r.success_tolerance, r.success),
                        py::make_tuple(r.peak_joint_force, r.peak_joint_torque, r.joint_force_limit,
                                       r.joint_torque_limit, r.loads_within_limits),
                        r.evaluations, r.seconds);
}
ac::ClosedLoopResult closedLoopFromState(const py::tuple& state) {
  const py::tuple t = pickleState(state, 7, "ClosedLoopResult");
  ac::ClosedLoopResult r;
  r.controller = t[0].cast<std::string>();
  r.log = closedLoopLogFromState(t[1]);
  const py::tuple settings = pickleState(t[2], 7, "ClosedLoopResult (settings)");
  r.duration = settings[0].cast<double>();
  r.hold = settings[1].cast<double>();
  r.period = settings[2].cast<double>();
  r.delay = settings[3].cast<int>();
  r.sigma_q = settings[4].cast<double>();
  r.sigma_qd = settings[5].cast<double>();
  r.seed = settings[6].cast<std::uint64_t>();
  const py::tuple errors = pickleState(t[3], 8, "ClosedLoopResult (errors)");
  double* figures[] = {&r.trajectory_end_error, &r.final_error, &r.final_error_qd, &r.max_tracking_error,
                       &r.saturated_fraction, &r.effort, &r.success_tolerance};
  for (int i = 0; i < 7; ++i) *figures[i] = errors[i].cast<double>();
  r.success = errors[7].cast<bool>();
  const py::tuple loads = pickleState(t[4], 5, "ClosedLoopResult (loads)");
  r.peak_joint_force = loads[0].cast<Eigen::VectorXd>();
  r.peak_joint_torque = loads[1].cast<Eigen::VectorXd>();
  r.joint_force_limit = loads[2].cast<Eigen::VectorXd>();
  r.joint_torque_limit = loads[3].cast<Eigen::VectorXd>();
  r.loads_within_limits = loads[4].cast<bool>();
  r.evaluations = t[5].cast<long>();
  r.seconds = t[6].cast<double>();
  return r;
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

// The period map travels as its model and options (a new workspace on the other side).
py::tuple periodMapState(const PeriodMapHandle& p) {
  return py::make_tuple(p.model, p.options.method == ac::PeriodMapMethod::Dopri5 ? "dopri5" : "extrapolation",
                        dopri5State(p.options.integrator));
}
std::shared_ptr<PeriodMapHandle> periodMapFromState(const py::tuple& state) {
  const py::tuple t = pickleState(state, 3, "PeriodMap");
  ac::PeriodMapOptions o;
  o.method = t[1].cast<std::string>() == "dopri5" ? ac::PeriodMapMethod::Dopri5 : ac::PeriodMapMethod::Extrapolation;
  o.integrator = dopri5FromState(t[2]);
  return std::make_shared<PeriodMapHandle>(t[0].cast<ModelPtr>(), o);
}

// LQR of (A, B) and about an equilibrium of the arm (armopt lqr).
void bindLqr(py::module_& m) {
  m.def(
      "linear_quadratic_regulator",
      [](py::object A, py::object B, py::object Q, py::object R) {
        const Mat a(A, "A"), b(B, "B", a.rows()), q(Q, "Q", a.rows(), a.rows()), r(R, "R", b.cols(), b.cols());
        const auto res = ac::linearQuadraticRegulator(a.matrix(), b.matrix(), q.matrix(), r.matrix());
        return py::make_tuple(res.K, res.S);
      },
      py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"),
      "Continuous LQR of xdot = A x + B u: (K, S) with u = -K x and S from the CARE (as Drake's).");
  m.def(
      "discrete_time_linear_quadratic_regulator",
      [](py::object A, py::object B, py::object Q, py::object R) {
        const Mat a(A, "A"), b(B, "B", a.rows()), q(Q, "Q", a.rows(), a.rows()), r(R, "R", b.cols(), b.cols());
        const auto res = ac::discreteTimeLinearQuadraticRegulator(a.matrix(), b.matrix(), q.matrix(), r.matrix());
        return py::make_tuple(res.K, res.S);
      },
      py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"),
      "Discrete LQR of x+ = A x + B u: (K, S) with u = -K x and S from the DARE (as Drake's, MATLAB dlqr).");

  py::class_<ac::EquilibriumDesign>(m, "LqrDesign", "An LQR about an equilibrium of the arm (u = u* - K (x - x*)).")
      .def_property_readonly("K", [](const ac::EquilibriumDesign& d) { return d.lqr.K; }, "Gain, nq x 2nq.")
      .def_property_readonly("S", [](const ac::EquilibriumDesign& d) { return d.lqr.S; }, "Riccati solution.")
      .def_property_readonly("A", [](const ac::EquilibriumDesign& d) { return d.lqr.A; }, "df/dx at (x*, u*).")
      .def_property_readonly("B", [](const ac::EquilibriumDesign& d) { return d.lqr.B; }, "df/du at (x*, u*).")
      .def_property_readonly("A_d", [](const ac::EquilibriumDesign& d) { return d.lqr.A_d; }, "Zero-order hold (discrete).")
      .def_property_readonly("B_d", [](const ac::EquilibriumDesign& d) { return d.lqr.B_d; })
      .def_property_readonly("x", [](const ac::EquilibriumDesign& d) { return d.lqr.x_equilibrium; }, "x* (rad, rad/s).")
      .def_property_readonly("u", [](const ac::EquilibriumDesign& d) { return d.lqr.u_equilibrium; }, "u* (N m).")
      .def_property_readonly("Q", [](const ac::EquilibriumDesign& d) { return d.Q; })
      .def_property_readonly("R", [](const ac::EquilibriumDesign& d) { return d.R; })
      .def_property_readonly(
          "dt", [](const ac::EquilibriumDesign& d) { return d.lqr.discrete() ? py::object(py::float_(d.lqr.period)) : py::object(py::none()); },
          "Controller period (s) of a discrete design, None for the continuous one.")
      .def_property_readonly("closed_loop_eigenvalues",
                             [](const ac::EquilibriumDesign& d) { return d.lqr.closed_loop_eigenvalues; },
                             "Sorted by (real, imaginary); s-plane, or z-plane when discrete.")
      .def_property_readonly("riccati_residual", [](const ac::EquilibriumDesign& d) { return d.lqr.riccati_residual; })
      .def_property_readonly("json", [](const ac::EquilibriumDesign& d) { return jsonToPython(ac::equilibriumDesignJson(d)); },
                             "The JSON of `armopt lqr --json` as a dict (with \"roa\" when estimated).")
      .def_property_readonly(
          "region_of_attraction",
          [](const ac::EquilibriumDesign& d) {
            return d.region_of_attraction ? py::object(jsonToPython(ac::equilibriumDesignJson(d)).attr("get")("roa"))
                                          : py::object(py::none());
          },
          "The estimate (dict: radius rad, fraction, ...) or None.")
      .def("report", &ac::equilibriumDesignReport, "The text `armopt lqr` prints.")
      .def(py::pickle(&designState, &designFromState))
      .def(
          "control",
          [](const ac::EquilibriumDesign& d, py::object x) { return d.lqr.control(Vec(x, "x", d.lqr.K.cols()).map()); },
          py::arg("x"), "u* - K (x - x*) (N m), unsaturated.");

  m.def(
      "lqr",
      [](const ModelHandle& h, py::object x, py::object q, py::object r, py::object u, py::object dt, py::object bounds_u,
         int roa, std::uint64_t seed, int threads) {
        const int n = h.model->nq();
        const Vec X(x, "x", 2 * n);
        ac::EquilibriumDesignOptions o;
        if (!u.is_none()) o.u_equilibrium = Vec(u, "u", n).vector();
        if (!dt.is_none()) o.period = dt.cast<double>();
        if (!q.is_none()) o.q_diagonal = isScalar(q)
                                              ? Eigen::VectorXd::Constant(1, q.cast<double>()) : Vec(q, "q").vector();
        if (!r.is_none()) o.r_diagonal = isScalar(r)
                                              ? Eigen::VectorXd::Constant(1, r.cast<double>()) : Vec(r, "r").vector();
        if (!bounds_u.is_none()) {
          if (isScalar(bounds_u)) {
            o.u_max = Eigen::VectorXd::Constant(n, bounds_u.cast<double>());
            o.u_min = -o.u_max;
          } else {
            const Mat b(bounds_u, "bounds_u", n, 2);
            o.u_min = b.map().col(0);
            o.u_max = b.map().col(1);
          }
        }
        if (roa < 0) throw py::value_error("roa: the number of samples must be >= 0");
        if (roa > 0) {
          ac::RegionOfAttractionOptions ro;
          ro.samples = roa;
          ro.seed = seed;
          ro.threads = threads;
          o.region_of_attraction = ro;
        }
        const Eigen::VectorXd xs = X.vector();
        py::gil_scoped_release release;
        return ac::designEquilibriumLqr(*h.model, xs, o);
      },
      py::arg("model").none(false), py::arg("x"), py::arg("q") = py::none(), py::arg("r") = py::none(),
      py::arg("u") = py::none(), py::arg("dt") = py::none(), py::arg("bounds_u") = py::none(), py::arg("roa") = 0,
      py::arg("seed") = 1, py::arg("threads") = 0,
      R"(LQR about the resting pose x = (q*, 0) (rad), as `armopt lqr` (designEquilibriumLqr).

q, r: diagonals of Q and R (a number broadcasts; default ones); u: u* (N m; default the holding
torque); dt: controller period (s) for the discrete design (exact zero-order hold), None =
continuous; bounds_u: torque saturation for the region of attraction (a number U = +-U, or nq x 2
[lo, hi], N m); roa: samples per radius of the region-of-attraction estimate (0 = none), seed and
threads of it. The GIL is released.)");
}

// The tracking reference of an optimized trajectory.
void bindTrackingReference(py::module_& m) {
  py::class_<ReferenceHandle, std::shared_ptr<ReferenceHandle>>(m, "TrackingReference",
                                                                "An optimized trajectory on the controller's ticks.")
      .def_property_readonly("rate", [](const ReferenceHandle& r) { return r.reference->rate(); }, "Hz.")
      .def_property_readonly("period", [](const ReferenceHandle& r) { return r.reference->period(); }, "s.")
      .def_property_readonly("duration", [](const ReferenceHandle& r) { return r.reference->duration(); }, "T (s).")
      .def_property_readonly("ticks", [](const ReferenceHandle& r) { return r.reference->ticks(); }, "N = ceil(T / h).")
      .def_property_readonly("x_ref", [](const ReferenceHandle& r) { return Eigen::MatrixXd(r.reference->states().transpose()); },
                             "(N + 1) x nx: the reference at the ticks.")
      .def_property_readonly("u_ff", [](const ReferenceHandle& r) { return Eigen::MatrixXd(r.reference->feedForward().transpose()); },
                             "N x nu: the feed-forward held over each period (N m).")
      .def_property_readonly("final_state", [](const ReferenceHandle& r) { return r.reference->finalState(); })
      .def_property_readonly("hold_torque", [](const ReferenceHandle& r) { return r.reference->holdTorque(); })
      .def(
          "control",
          [](const ReferenceHandle& r, double t) {
            Eigen::VectorXd u(r.reference->nu());
            r.reference->control(t, u);
            return u;
          },
          py::arg("t"), "The control interpolant at t (s), u_hold past T (N m).")
      .def(py::pickle(&referenceState, &referenceFromState));  // results.inc

  m.def(
      "tracking_reference",
      [](py::object plan, py::object trajectory, double rate) {
        auto h = std::make_shared<ReferenceHandle>();
        ac::ReferenceOptions o;
        o.rate = h->rate = rate;
        if (py::isinstance<OptimizeResult>(plan)) {
          const OptimizeResult& r = plan.cast<const OptimizeResult&>();
          h->problem = r.problem;
          h->trajectory = r.report.result.trajectory;
        } else {
          h->problem = std::make_shared<const aoc::ArmProblem>(aoc::loadProblem(pathArgument(plan, "plan")));
          if (trajectory.is_none()) throw py::value_error("trajectory: a problem path needs its trajectory CSV");
          h->trajectory = aoc::readTrajectory(pathArgument(trajectory, "trajectory"), h->problem->joints());
        }
        h->reference = std::make_shared<const ac::TrackingReference>(ac::armReference(*h->problem, h->trajectory, o));
        return h;
      },
      py::arg("plan"), py::arg("trajectory") = py::none(), py::arg("rate") = 100.0,
      "The tracking reference of an optimize result (or of a problem file and its trajectory CSV) at `rate` Hz.");
}

// TVLQR gains along a reference.
void bindTvlqr(py::module_& m) {
  py::class_<ac::Tvlqr, TvlqrPtr>(m, "Tvlqr", "Time-varying LQR gains along a reference (u_k = u_ff,k - K_k (x - x_ref,k)).")
      .def_readonly("period", &ac::Tvlqr::period, "s.")
      .def_readonly("t", &ac::Tvlqr::t, "Ticks t_k = k h, k = 0..N (s).")
      .def_property_readonly("x_ref", [](const ac::Tvlqr& g) { return Eigen::MatrixXd(g.x_ref.transpose()); }, "(N + 1) x nx.")
      .def_property_readonly("u_ff", [](const ac::Tvlqr& g) { return Eigen::MatrixXd(g.u_ff.transpose()); }, "N x nu (N m).")
      .def_property_readonly("K", [](const ac::Tvlqr& g) { return stack(g.K); }, "(N, nu, nx) gains.")
      .def_property_readonly("S", [](const ac::Tvlqr& g) { return stack(g.S); }, "(N + 1, nx, nx) cost-to-go.")
      .def_property_readonly("A", [](const ac::Tvlqr& g) { return stack(g.A); }, "(N, nx, nx) period-map Jacobians.")
      .def_property_readonly("B", [](const ac::Tvlqr& g) { return stack(g.B); }, "(N, nx, nu).")
      .def_readonly("hold_defect", &ac::Tvlqr::hold_defect, "Per period (rad, rad/s).")
      .def_readonly("Q", &ac::Tvlqr::Q)
      .def_readonly("R", &ac::Tvlqr::R)
      .def_readonly("Qf", &ac::Tvlqr::Qf)
      .def_property_readonly("hold_K", [](const ac::Tvlqr& g) { return g.hold.K; }, "K_inf of the hold after T.")
      .def_readonly("design_seconds", &ac::Tvlqr::design_seconds)
      .def_property_readonly("json", [](const ac::Tvlqr& g) { return jsonToPython(ac::tvlqrGainsJson(g)); })
      .def("to_csv", [](const ac::Tvlqr& g, py::object p) { ac::writeTvlqrGainsCsv(pathArgument(p, "path"), g); }, py::arg("path"))
      .def("to_json", [](const ac::Tvlqr& g, py::object p) { ac::writeTvlqrGainsJson(pathArgument(p, "path"), g); }, py::arg("path"))
      .def(py::pickle(&tvlqrState, &tvlqrFromState));

  m.def(
      "design_tvlqr",
      [](const ReferenceHandle& r, py::object Q, py::object R, py::object Qf) {
        const int nx = r.reference->nx(), nu = r.reference->nu();
        ac::TvlqrOptions o;
        o.Q = optionalMatrix(Q, "Q", nx, nx);
        o.R = optionalMatrix(R, "R", nu, nu);
        if (!Qf.is_none()) o.Qf = Mat(Qf, "Qf", nx, nx).matrix();
        py::gil_scoped_release release;
        return std::make_shared<ac::Tvlqr>(ac::designTvlqr(*r.reference, o));
      },
      py::arg("reference").none(false), py::arg("Q") = py::none(), py::arg("R") = py::none(), py::arg("Qf") = py::none(),
      "TVLQR along the reference (per-step weights; defaults Q = diag(100 per angle, 1 per velocity), R = I, "
      "Qf = the hold's S). The GIL is released.");
}

// One closed-loop run (track) and its log.
void bindClosedLoop(py::module_& m) {
  py::class_<ac::ClosedLoopLog>(m, "ClosedLoopLog", "One row per tick (docs/formats.md, \"Closed-loop log\").")
      .def_readonly("t", &ac::ClosedLoopLog::t)
      .def_readonly("q", &ac::ClosedLoopLog::q)
      .def_readonly("qd", &ac::ClosedLoopLog::qd)
      .def_readonly("u", &ac::ClosedLoopLog::u)
      .def_readonly("q_ref", &ac::ClosedLoopLog::q_ref)
      .def_readonly("qd_ref", &ac::ClosedLoopLog::qd_ref)
      .def_readonly("u_ff", &ac::ClosedLoopLog::u_ff)
      .def_readonly("q_meas", &ac::ClosedLoopLog::q_meas)
      .def_readonly("qd_meas", &ac::ClosedLoopLog::qd_meas)
      .def("to_csv", [](const ac::ClosedLoopLog& l, py::object p) { ac::writeClosedLoopLog(pathArgument(p, "path"), l); },
           py::arg("path"))
      .def(py::pickle(&closedLoopLogState, [](const py::tuple& t) { return closedLoopLogFromState(t); }));
  py::class_<ac::ClosedLoopResult>(m, "ClosedLoopResult", "A closed-loop run (docs/formats.md, \"Closed-loop summary JSON\").")
      .def_readonly("controller", &ac::ClosedLoopResult::controller)
      .def_readonly("log", &ac::ClosedLoopResult::log)
      .def_readonly("trajectory_end_error", &ac::ClosedLoopResult::trajectory_end_error, "rad.")
      .def_readonly("final_error", &ac::ClosedLoopResult::final_error, "rad, at the end of the hold.")
      .def_readonly("final_error_qd", &ac::ClosedLoopResult::final_error_qd, "rad/s.")
      .def_readonly("max_tracking_error", &ac::ClosedLoopResult::max_tracking_error, "rad.")
      .def_readonly("saturated_fraction", &ac::ClosedLoopResult::saturated_fraction)
      .def_readonly("effort", &ac::ClosedLoopResult::effort, "int u'u dt (N^2 m^2 s).")
      .def_readonly("success", &ac::ClosedLoopResult::success)
      .def_readonly("peak_joint_force", &ac::ClosedLoopResult::peak_joint_force)
      .def_readonly("peak_joint_torque", &ac::ClosedLoopResult::peak_joint_torque)
      .def_readonly("seconds", &ac::ClosedLoopResult::seconds)
      .def_property_readonly("summary", [](const ac::ClosedLoopResult& r) { return jsonToPython(ac::closedLoopSummaryJson(r)); })
      .def("to_csv", [](const ac::ClosedLoopResult& r, py::object p) { ac::writeClosedLoopLog(pathArgument(p, "path"), r.log); },
           py::arg("path"), "Writes the log CSV.")
      .def("write_summary", [](const ac::ClosedLoopResult& r, py::object p) { ac::writeClosedLoopSummary(pathArgument(p, "path"), r); },
           py::arg("path"))
      .def(py::pickle(&closedLoopState, &closedLoopFromState));

  m.def(
      "track",
      [](const ModelHandle& plant, const ReferenceHandle& ref, py::object controller, py::object Q, py::object R,
         py::object kp, py::object kd, double hold, double sigma_q, double sigma_qd, std::uint64_t seed, int delay,
         double success_tolerance, py::object initial_state) {
        const int nx = ref.reference->nx(), nu = ref.reference->nu();
        const ControllerSpec spec = controllerSpec(controller, Q, R, kp, kd, nx, nu);
        const ac::ClosedLoopOptions o =
            closedLoopOptions(hold, sigma_q, sigma_qd, seed, delay, success_tolerance, initial_state, nx);
        py::gil_scoped_release release;
        const auto c = makeController(spec, ref.reference);
        return ac::simulateClosedLoop(*plant.model, *ref.reference, *c, o);
      },
      py::arg("plant").none(false), py::arg("reference").none(false), py::arg("controller") = "tvlqr",
      py::arg("Q") = py::none(), py::arg("R") = py::none(), py::arg("kp") = py::none(), py::arg("kd") = py::none(),
      py::arg("hold") = 1.0, py::arg("sigma_q") = 0.0, py::arg("sigma_qd") = 0.0, py::arg("seed") = 0,
      py::arg("delay") = 0, py::arg("success_tolerance") = 0.02, py::arg("initial_state") = py::none(),
      R"(Runs the closed loop of `controller` on `plant` (a Model, normally not the planning one).

controller: "tvlqr" (designed with Q, R), "lqr" (the hold's gain along the way), "pd" (kp N m/rad,
kd N m s/rad per joint), "open-loop", a Tvlqr from design_tvlqr, or a callable u = f(t, x_measured)
sampled at the reference's rate. hold: s after T; sigma_q (rad), sigma_qd (rad/s): sensor noise
(seeded); delay: whole periods. The GIL is released (a callable takes it for each call).)");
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

// The Riccati equations and the Lyapunov (Stein) equations of riccati.hpp.
void bindRiccati(py::module_& m) {
  py::class_<ac::RiccatiSolution>(m, "RiccatiSolution", "The stabilizing solution of an algebraic Riccati equation.")
      .def_readonly("S", &ac::RiccatiSolution::S, "nx x nx, exactly symmetric.")
      .def_readonly("relative_residual", &ac::RiccatiSolution::relative_residual,
                    "care_residual / dare_residual of S (extended precision).")
      .def_readonly("iterations", &ac::RiccatiSolution::iterations,
                    "Sign-function (plus refinement), doubling or Newton iterations.")
      .def(py::pickle([](const ac::RiccatiSolution& s) { return py::make_tuple(s.S, s.relative_residual, s.iterations); },
                      [](const py::tuple& state) {
                        const py::tuple t = pickleState(state, 3, "RiccatiSolution");
                        return ac::RiccatiSolution{t[0].cast<Eigen::MatrixXd>(), t[1].cast<double>(), t[2].cast<int>()};
                      }))
      .def("__repr__", [](const ac::RiccatiSolution& s) {
        return "<armopt.RiccatiSolution " + std::to_string(s.S.rows()) + "x" + std::to_string(s.S.cols()) +
               ", relative_residual " + core::formatNumber(s.relative_residual) + ">";
      });
  const ac::CareOptions care;
  const ac::DareOptions dare;
  m.def(
      "continuous_algebraic_riccati_equation",
      [](py::object A, py::object B, py::object Q, py::object R, const std::string& method, int refinement_steps,
         double rank_tolerance, double symmetry_tolerance, double convergence_tolerance, int max_iterations,
         py::object initial_gain) {
        const LinearQuadratic s = linearQuadratic(A, B, Q, R);
        ac::CareOptions o;
        if (method == "newton")
          o.method = ac::CareMethod::Newton;
        else if (method != "sign-function")
          throw py::value_error("method: expected \"sign-function\" or \"newton\", got \"" + method + "\"");
        if (refinement_steps < 0) throw py::value_error("refinement_steps: must be >= 0");
        o.refinement_steps = refinement_steps;
        riccatiOptions(o, rank_tolerance, symmetry_tolerance, convergence_tolerance, max_iterations, initial_gain, s);
        py::gil_scoped_release release;
        return ac::continuousAlgebraicRiccatiEquation(s.A, s.B, s.Q, s.R, o);
      },
      py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"), py::arg("method") = "sign-function",
      py::arg("refinement_steps") = care.refinement_steps, py::arg("rank_tolerance") = care.rank_tolerance,
      py::arg("symmetry_tolerance") = care.symmetry_tolerance,
      py::arg("convergence_tolerance") = care.convergence_tolerance, py::arg("max_iterations") = care.max_iterations,
      py::arg("initial_gain") = py::none(),
      R"(The stabilizing S of A'S + S A - S B R^-1 B'S + Q = 0 (CARE) -> RiccatiSolution.

Q = Q' >= 0, R = R' > 0, (A, B) stabilizable and (Q, A) detectable, checked first (PBH test at
rank_tolerance); a refusal raises ValueError naming the condition and the eigenvalue. method:
"sign-function" (Byers' scaled Newton iteration on the Hamiltonian, as Drake's
ContinuousAlgebraicRiccatiEquation, then refinement_steps Newton corrections) or "newton"
(Kleinman, from initial_gain (nu x nx, stabilizing) or a computed one). A non-converging iteration
raises RuntimeError. control/include/armopt/control/riccati.hpp has the references. The GIL is
released.)");
  m.def(
      "discrete_algebraic_riccati_equation",
      [](py::object A, py::object B, py::object Q, py::object R, const std::string& method, double rank_tolerance,
         double symmetry_tolerance, double convergence_tolerance, int max_iterations, py::object initial_gain,
         int max_initial_steps) {
        const LinearQuadratic s = linearQuadratic(A, B, Q, R);
        ac::DareOptions o;
        if (method == "newton")
          o.method = ac::DareMethod::Newton;
        else if (method != "doubling")
          throw py::value_error("method: expected \"doubling\" or \"newton\", got \"" + method + "\"");
        riccatiOptions(o, rank_tolerance, symmetry_tolerance, convergence_tolerance, max_iterations, initial_gain, s);
        if (max_initial_steps < 1) throw py::value_error("max_initial_steps: must be >= 1");
        o.max_initial_steps = max_initial_steps;
        py::gil_scoped_release release;
        return ac::discreteAlgebraicRiccatiEquation(s.A, s.B, s.Q, s.R, o);
      },
      py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"), py::arg("method") = "doubling",
      py::arg("rank_tolerance") = dare.rank_tolerance, py::arg("symmetry_tolerance") = dare.symmetry_tolerance,
      py::arg("convergence_tolerance") = dare.convergence_tolerance, py::arg("max_iterations") = dare.max_iterations,
      py::arg("initial_gain") = py::none(), py::arg("max_initial_steps") = dare.max_initial_steps,
      R"(The stabilizing S of A'S A - S - A'S B (R + B'S B)^-1 B'S A + Q = 0 (DARE) -> RiccatiSolution.

The same conditions and refusals as continuous_algebraic_riccati_equation. method: "doubling"
(the structure-preserving doubling algorithm; A may be singular) or "newton" (Hewer, from
initial_gain or the first stabilizing gain of the Riccati difference equation, at most
max_initial_steps steps). The GIL is released.)");
  m.def(
      "care_residual",
      [](py::object A, py::object B, py::object Q, py::object R, py::object S) {
        const LinearQuadratic s = linearQuadratic(A, B, Q, R);
        return ac::careResidual(s.A, s.B, s.Q, s.R, Mat(S, "S", s.A.rows(), s.A.rows()).matrix());
      },
      py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"), py::arg("S"),
      "||A'S + SA - SGS + Q||_F / (||A'S||_F + ||SA||_F + ||SGS||_F + ||Q||_F), G = B R^-1 B', in extended precision.");
  m.def(
      "dare_residual",
      [](py::object A, py::object B, py::object Q, py::object R, py::object S) {
        const LinearQuadratic s = linearQuadratic(A, B, Q, R);
        return ac::dareResidual(s.A, s.B, s.Q, s.R, Mat(S, "S", s.A.rows(), s.A.rows()).matrix());
      },
      py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R"), py::arg("S"),
      "The DARE's residual relative to its terms (as care_residual), in extended precision.");
  m.def(
      "solve_continuous_lyapunov",
      [](py::object A, py::object C) {
        const Mat a = squareMatrix(A, "A");
        return ac::solveContinuousLyapunov(a.matrix(), Mat(C, "C", a.rows(), a.rows()).matrix());
      },
      py::arg("A"), py::arg("C"),
      "X with A'X + X A + C = 0 (Bartels-Stewart; note the sign and transpose: scipy's solve_continuous_lyapunov(a, q) "
      "solves a X + X a^H = q). ValueError when singular (lambda_i + conj(lambda_j) = 0).");
  m.def(
      "solve_discrete_lyapunov",
      [](py::object A, py::object C) {
        const Mat a = squareMatrix(A, "A");
        return ac::solveDiscreteLyapunov(a.matrix(), Mat(C, "C", a.rows(), a.rows()).matrix());
      },
      py::arg("A"), py::arg("C"),
      "X with A'X A - X + C = 0 (the Stein equation; scipy's solve_discrete_lyapunov(a, q) solves a X a^H - X + q = 0, "
      "i.e. this with A = a'). ValueError when singular (lambda_i conj(lambda_j) = 1).");
}

// The arm's one-period map under a held input and its exact Jacobians (period_map.hpp).
void bindPeriodMap(py::module_& m) {
  const ac::PeriodMapOptions defaults;
  py::class_<PeriodMapHandle, std::shared_ptr<PeriodMapHandle>>(m, "PeriodMap", R"(The arm's flow over one period h with u held.

map(x, u, h) = Phi(x, u, h): the state (rad, rad/s) h seconds after x under the constant torque u
(N m); jacobians(x, u, h) -> (x_next, A = dPhi/dx, B = dPhi/du) from the variational equations
integrated with the state (exact to the integration tolerance, unlike one RK4 step's Jacobians).
These are the A_k, B_k of design_tvlqr. method: "extrapolation" (Gragg-Bulirsch-Stoer, the
default) or "dopri5" for the variational equations (map() always uses DOPRI5), at rtol, atol.
Holds its workspaces: not shared between threads, each thread makes its own.)")
      .def(py::init([](ModelPtr model, const std::string& method, double rtol, double atol, long max_steps) {
             ac::PeriodMapOptions o;
             if (method == "dopri5")
               o.method = ac::PeriodMapMethod::Dopri5;
             else if (method != "extrapolation")
               throw py::value_error("method: expected \"extrapolation\" or \"dopri5\", got \"" + method + "\"");
             if (!(rtol > 0.0 && rtol < 1.0)) throw py::value_error("rtol: must be in (0, 1)");
             if (!(atol > 0.0)) throw py::value_error("atol: must be > 0");
             if (max_steps < 1) throw py::value_error("max_steps: must be >= 1");
             o.integrator.rtol = rtol;
             o.integrator.atol = atol;
             o.integrator.max_steps = max_steps;
             return std::make_shared<PeriodMapHandle>(std::move(model), o);
           }),
           py::arg("model").none(false), py::arg("method") = "extrapolation", py::arg("rtol") = defaults.integrator.rtol,
           py::arg("atol") = defaults.integrator.atol, py::arg("max_steps") = defaults.integrator.max_steps)
      .def_property_readonly("model", [](const PeriodMapHandle& p) { return p.model; })
      .def_property_readonly("nx", [](const PeriodMapHandle& p) { return p.map.nx(); })
      .def_property_readonly("nu", [](const PeriodMapHandle& p) { return p.map.nu(); })
      .def(
          "map",
          [](PeriodMapHandle& p, py::object x, py::object u, double h) {
            const Vec X(x, "x", p.map.nx()), U(u, "u", p.map.nu());
            Eigen::VectorXd next(p.map.nx());
            p.map.map(X.map(), U.map(), h, next);
            return next;
          },
          py::arg("x"), py::arg("u"), py::arg("h"), "x_next = Phi(x, u, h) (h > 0 s).")
      .def(
          "jacobians",
          [](PeriodMapHandle& p, py::object x, py::object u, double h) {
            const int nx = p.map.nx(), nu = p.map.nu();
            const Vec X(x, "x", nx), U(u, "u", nu);
            Eigen::VectorXd next(nx);
            Eigen::MatrixXd A(nx, nx), B(nx, nu);
            p.map.jacobians(X.map(), U.map(), h, next, A, B);
            return py::make_tuple(std::move(next), std::move(A), std::move(B));
          },
          py::arg("x"), py::arg("u"), py::arg("h"), "(x_next, A = dPhi/dx (nx x nx), B = dPhi/du (nx x nu)).")
      .def_property_readonly(
          "stats",
          [](const PeriodMapHandle& p) {
            const core::IntegratorStats s = p.map.stats();
            py::dict d;
            d["steps"] = s.steps;
            d["accepted"] = s.accepted;
            d["rejected"] = s.rejected;
            d["evaluations"] = s.evaluations;
            return d;
          },
          "Integrator steps and right-hand sides since construction (dict).")
      .def(py::pickle(&periodMapState, &periodMapFromState));  // the model and options; a new workspace
}

// The region-of-attraction estimate on its own (region_of_attraction.hpp).
void bindRegionOfAttraction(py::module_& m) {
  py::class_<ac::RegionOfAttractionOptions>(m, "RegionOfAttractionOptions",
                                           "Settings of region_of_attraction (defaults as `armopt lqr --roa`).")
      .def(py::init<>())
      .def_readwrite("samples", &ac::RegionOfAttractionOptions::samples, "Initial deviations per radius.")
      .def_readwrite("success_fraction", &ac::RegionOfAttractionOptions::success_fraction,
                     "Converging fraction that accepts a radius.")
      .def_readwrite("horizon", &ac::RegionOfAttractionOptions::horizon, "Simulated seconds per sample.")
      .def_readwrite("convergence_tolerance", &ac::RegionOfAttractionOptions::convergence_tolerance,
                     "||x(horizon) - x*||_inf below this converged (rad, rad/s).")
      .def_readwrite("max_radius", &ac::RegionOfAttractionOptions::max_radius, "Upper end of the bisection (rad).")
      .def_readwrite("radius_tolerance", &ac::RegionOfAttractionOptions::radius_tolerance, "Bisection bracket (rad).")
      .def_readwrite("seed", &ac::RegionOfAttractionOptions::seed)
      .def_readwrite("threads", &ac::RegionOfAttractionOptions::threads, "0 = every core; the result does not depend on it.")
      .def_property(
          "rtol", [](const ac::RegionOfAttractionOptions& o) { return o.integrator.rtol; },
          [](ac::RegionOfAttractionOptions& o, double v) { o.integrator.rtol = v; }, "DOPRI5 relative tolerance.")
      .def_property(
          "atol", [](const ac::RegionOfAttractionOptions& o) { return o.integrator.atol; },
          [](ac::RegionOfAttractionOptions& o, double v) { o.integrator.atol = v; }, "DOPRI5 absolute tolerance.")
      .def_property(
          "max_steps", [](const ac::RegionOfAttractionOptions& o) { return o.integrator.max_steps; },
          [](ac::RegionOfAttractionOptions& o, long v) { o.integrator.max_steps = v; }, "DOPRI5 steps per sample.")
      .def(py::pickle(&roaOptionsState, [](const py::tuple& t) { return roaOptionsFromState(t); }));

  py::class_<ac::RegionOfAttractionResult>(m, "RegionOfAttraction", "A sampled estimate (not a certificate).")
      .def_readonly("radius", &ac::RegionOfAttractionResult::radius, "Largest accepted radius (rad; 0 if none).")
      .def_readonly("fraction", &ac::RegionOfAttractionResult::fraction, "Its converging fraction.")
      .def_readonly("failed_radius", &ac::RegionOfAttractionResult::failed_radius,
                    "Smallest refused radius above it (rad; inf when max_radius was accepted).")
      .def_readonly("failed_fraction", &ac::RegionOfAttractionResult::failed_fraction)
      .def_readonly("reached_max_radius", &ac::RegionOfAttractionResult::reached_max_radius)
      .def_property_readonly(
          "trials",
          [](const ac::RegionOfAttractionResult& r) {
            py::list l;
            for (const auto& t : r.trials) l.append(py::make_tuple(t.radius, t.converged, t.fraction));
            return l;
          },
          "Every tested radius in the order tested: (radius rad, converged samples, fraction).")
      .def_readonly("simulations", &ac::RegionOfAttractionResult::simulations)
      .def_readonly("evaluations", &ac::RegionOfAttractionResult::evaluations, "Right-hand sides over all simulations.")
      .def(py::pickle(&roaState, [](const py::tuple& t) { return roaFromState(t); }));

  m.def(
      "region_of_attraction",
      [](const ModelHandle& h, const ac::EquilibriumDesign& design, py::object bounds_u, py::object options,
         const py::kwargs& fields) {
        const auto [lo, hi] = saturation(design, bounds_u);
        const ac::RegionOfAttractionOptions o = roaOptions(options, fields);
        py::gil_scoped_release release;
        return ac::estimateRegionOfAttraction(*h.model, design.lqr, lo, hi, o);
      },
      py::arg("model").none(false), py::arg("design").none(false), py::arg("bounds_u") = py::none(),
      py::arg("options") = py::none(),
      R"(Estimates the region of attraction of an LQR design (from lqr) on `model` under saturation.

The closed loop u = clamp(u* - K (x - x*), lo, hi) (sampled and held at the design's dt when
discrete) runs on the full nonlinear model from deviations on the max-norm sphere
||q0 - q*||_inf = r, qd0 = 0; a radius is accepted when success_fraction of the samples end within
convergence_tolerance of x* after horizon s, and bisection finds the largest. bounds_u: None =
the design's bounds_u (unbounded when it had none), a number U = +-U, or nq x 2 [lo, hi] (N m).
options: a RegionOfAttractionOptions; its fields may also be given as keywords (samples=100,
seed=1, horizon=10, threads=0, ...). `armopt lqr --roa N` runs the same estimate. The GIL is
released.)");
  m.def(
      "final_deviations",
      [](const ModelHandle& h, const ac::EquilibriumDesign& design, double radius, py::object bounds_u,
         py::object options, const py::kwargs& fields) {
        const auto [lo, hi] = saturation(design, bounds_u);
        const ac::RegionOfAttractionOptions o = roaOptions(options, fields);
        py::gil_scoped_release release;
        const std::vector<double> d = ac::finalDeviations(*h.model, design.lqr, lo, hi, radius, o);
        return Eigen::VectorXd(Eigen::Map<const Eigen::VectorXd>(d.data(), static_cast<Eigen::Index>(d.size())));
      },
      py::arg("model").none(false), py::arg("design").none(false), py::arg("radius"), py::arg("bounds_u") = py::none(),
      py::arg("options") = py::none(),
      "||x(horizon) - x*||_inf of every sample at `radius` (rad), in sample order (inf where the integration "
      "failed): what region_of_attraction counts. The same arguments. The GIL is released.");
  m.def(
      "sample_direction",
      [](std::uint64_t seed, std::uint64_t index, int nq) { return ac::sampleDirection(seed, index, nq); },
      py::arg("seed"), py::arg("index"), py::arg("nq"),
      "Sample `index`'s unit deviation dq: uniform on the surface of the cube [-1, 1]^nq.");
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

void bindControl(py::module_& m) {
  bindLqr(m);
  bindTrackingReference(m);
  bindTvlqr(m);
  bindClosedLoop(m);
  bindMonteCarlo(m);
  bindRiccati(m);
  bindPeriodMap(m);
  bindRegionOfAttraction(m);
  bindTrackResult(m);
  bindTrack(m);
}

}  // namespace armopt::python
