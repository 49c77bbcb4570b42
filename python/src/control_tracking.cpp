// Bindings of tracking in armopt::control (control/include/armopt/control/reference.hpp,
// period_map.hpp, tvlqr.hpp, controller.hpp, closed_loop.hpp): the tracking reference of an
// optimized trajectory, the arm's period map, TVLQR design and closed-loop runs under a
// controller (the one monte_carlo in control_track.cpp also runs).
#include "common.hpp"

#include <nlohmann/json.hpp>

#include "armopt/arm_optimal_control/arm_dynamics.hpp"
#include "armopt/arm_optimal_control/problem_file.hpp"
#include "armopt/arm_optimal_control/trajectory_file.hpp"
#include "armopt/control/closed_loop.hpp"
#include "armopt/control/controller.hpp"
#include "armopt/control/period_map.hpp"
#include "armopt/control/reference.hpp"
#include "armopt/control/tvlqr.hpp"
#include "control.hpp"
#include "results.hpp"
#include "track_result.hpp"

namespace armopt::python {

namespace ac = armopt::control;
namespace aoc = armopt::arm_optimal_control;

// Declared in control.hpp: monte_carlo (control_track.cpp) takes the same controller arguments.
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

namespace {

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

}  // namespace

void bindControlTracking(py::module_& m) {
  bindTrackingReference(m);
  bindTvlqr(m);
  bindClosedLoop(m);
  bindPeriodMap(m);
}

}  // namespace armopt::python
