// Bindings of armopt::control (control/include/armopt/control/*.hpp): LQR at an equilibrium and
// for (A, B), the tracking reference, TVLQR design, closed-loop runs and Monte Carlo over plants.
#include "common.hpp"

#include <nlohmann/json.hpp>

#include "armopt/arm_optimal_control/trajectory_file.hpp"
#include "armopt/control/closed_loop.hpp"
#include "armopt/control/controller.hpp"
#include "armopt/control/equilibrium_design.hpp"
#include "armopt/control/lqr.hpp"
#include "armopt/control/monte_carlo.hpp"
#include "armopt/control/reference.hpp"
#include "armopt/control/tvlqr.hpp"
#include "results.hpp"

namespace armopt::python {

namespace {

namespace ac = armopt::control;
namespace aoc = armopt::arm_optimal_control;
using ReferencePtr = std::shared_ptr<const ac::TrackingReference>;
using TvlqrPtr = std::shared_ptr<ac::Tvlqr>;  // the holder of the Python object (immutable there)

// A reference and the problem it belongs to (kept alive with it).
struct ReferenceHandle {
  std::shared_ptr<const aoc::ArmProblem> problem;
  ReferencePtr reference;
};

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
          py::arg("t"), "The control interpolant at t (s), u_hold past T (N m).");

  m.def(
      "tracking_reference",
      [](py::object plan, py::object trajectory, double rate) {
        auto h = std::make_shared<ReferenceHandle>();
        ac::ReferenceOptions o;
        o.rate = rate;
        if (py::isinstance<OptimizeResult>(plan)) {
          const OptimizeResult& r = plan.cast<const OptimizeResult&>();
          h->problem = r.problem;
          h->reference = std::make_shared<const ac::TrackingReference>(ac::armReference(*r.problem, r.report.result.trajectory, o));
        } else {
          h->problem = std::make_shared<const aoc::ArmProblem>(aoc::loadProblem(pathArgument(plan, "plan")));
          if (trajectory.is_none()) throw py::value_error("trajectory: a problem path needs its trajectory CSV");
          const auto tr = aoc::readTrajectory(pathArgument(trajectory, "trajectory"), h->problem->joints());
          h->reference = std::make_shared<const ac::TrackingReference>(ac::armReference(*h->problem, tr, o));
        }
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
      .def("to_json", [](const ac::Tvlqr& g, py::object p) { ac::writeTvlqrGainsJson(pathArgument(p, "path"), g); }, py::arg("path"));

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
           py::arg("path"));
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
           py::arg("path"));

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
      .def_property_readonly("json", [](const ac::MonteCarloResult& r) { return jsonToPython(ac::monteCarloJson(r)); });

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

}  // namespace

void bindControl(py::module_& m) {
  bindLqr(m);
  bindTrackingReference(m);
  bindTvlqr(m);
  bindClosedLoop(m);
  bindMonteCarlo(m);
}

}  // namespace armopt::python
