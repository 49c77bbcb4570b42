// Bindings of the LQR designs of armopt::control (control/include/armopt/control/riccati.hpp,
// lqr.hpp, equilibrium_design.hpp, region_of_attraction.hpp): the Riccati and Lyapunov solvers, LQR
// of (A, B), LQR about an equilibrium of the arm (`armopt lqr`) and its region of attraction.
#include "common.hpp"

#include <nlohmann/json.hpp>

#include <limits>

#include "armopt/control/equilibrium_design.hpp"
#include "armopt/control/lqr.hpp"
#include "armopt/control/region_of_attraction.hpp"
#include "armopt/control/riccati.hpp"
#include "armopt/core/io.hpp"
#include "control.hpp"

namespace armopt::python {

namespace ac = armopt::control;

// Pickled states (common.hpp, pickleState): every field, so that a round trip is exact. The
// equilibrium LQR is also the hold of a Tvlqr (control_tracking.cpp), hence outside the anonymous
// namespace.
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

namespace {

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

}  // namespace

void bindControlDesign(py::module_& m) {
  bindLqr(m);
  bindRiccati(m);
  bindRegionOfAttraction(m);
}

}  // namespace armopt::python
