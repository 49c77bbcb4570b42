// Bindings of armopt::dynamics: Model, forward/constraint/inverse dynamics, mass matrix, energy,
// kinematics, DifferentiableStep and simulate (dynamics/include/armopt/dynamics/*.hpp).
#include "common.hpp"

#include <nlohmann/json.hpp>

#include <cmath>

#include "armopt/core/io.hpp"
#include "armopt/core/json_reader.hpp"
#include "armopt/dynamics/aba.hpp"
#include "armopt/dynamics/constraint_dynamics.hpp"
#include "armopt/dynamics/kinematics.hpp"
#include "armopt/dynamics/rnea.hpp"
#include "armopt/dynamics/simulate.hpp"
#include "armopt/dynamics/step.hpp"

namespace armopt::python {

namespace {

namespace ad = armopt::dynamics;

struct ConstraintResult {
  Eigen::VectorXd qdd;
  RowMatrixXd f, r;
};

struct Energy {
  double kinetic = 0.0, potential = 0.0;
};

struct Kinematics {
  py::object rotations, positions, joint_positions, angular_velocities = py::none(), velocities = py::none();
};

// A DifferentiableStep with the model it refers to kept alive.
struct StepHandle {
  StepHandle(ModelPtr m, const ad::StepOptions& o) : model(std::move(m)), step(*model->model, o) {}
  ModelPtr model;
  ad::DifferentiableStep step;
};

// A new 1-D array of n entries filled from what compute() returns. The array is made first: making
// a Python object may run Python code (a collection) that lets another thread use the model's
// workspace, so the workspace is used only between here and the copy, with no Python in between.
template <class F>
py::array_t<double> intoNewArray(Eigen::Index n, F&& compute) {
  py::array_t<double> out(n);
  const auto& v = compute();
  std::copy(v.data(), v.data() + n, out.mutable_data());
  return out;
}

ad::StepOptions stepOptions(const std::string& method, const std::string& path, bool friction_per_joint) {
  ad::StepOptions o;
  o.method = ad::derivativeMethodFromString(method);
  if (path == "reduced")
    o.path = ad::DynamicsPath::Reduced;
  else if (path == "constraint")
    o.path = ad::DynamicsPath::Constraint;
  else
    throw py::value_error("path: expected \"reduced\" or \"constraint\", got \"" + path + "\"");
  o.friction_per_joint = friction_per_joint;
  return o;
}

void requireStepLength(double h) {
  if (!std::isfinite(h) || h == 0.0) throw py::value_error("h: the step length (s) must be finite and non-zero, got " + core::formatNumber(h));
}

std::string methodName(ad::DerivativeMethod m) {
  switch (m) {
    case ad::DerivativeMethod::Central: return "central";
    case ad::DerivativeMethod::Forward: return "forward";
    case ad::DerivativeMethod::Jet: return "jet";
    case ad::DerivativeMethod::JetDirect: return "jet-direct";
  }
  return "?";
}

ModelPtr withParameters(const ModelHandle& h, py::object densities, py::object friction) {
  ad::Model m = *h.model;
  const int n = m.nq();
  if (!densities.is_none()) {
    const Vec d(densities, "densities", n);
    for (int i = 0; i < n; ++i) m.links[i].density = d.map()[i];
  }
  if (!friction.is_none()) {
    const Vec k(isScalar(friction) ? py::object(py::make_tuple(friction)) : friction, "friction");
    if (k.size() != 1 && k.size() != n)
      throw py::value_error("friction: expected 1 (shared) or " + std::to_string(n) + " (per joint) entries, got " +
                            std::to_string(k.size()));
    m.friction.assign(k.map().data(), k.map().data() + k.size());
  }
  m.validate();
  return std::make_shared<ModelHandle>(std::move(m));
}

ad::Input simulationInput(py::handle inputs, int n) {
  if (inputs.is_none()) return ad::Input::zero();
  if (isPathLike(inputs)) return ad::Input::zeroOrderHold(core::readCsv(pathArgument(inputs, "inputs")), n);
  if (py::isinstance<py::tuple>(inputs) && py::len(inputs) == 2) {
    const auto tu = py::reinterpret_borrow<py::tuple>(inputs);
    const Vec t(tu[0], "inputs[0] (times)");
    const Mat u(tu[1], "inputs[1] (torques)", t.size(), n);
    return ad::Input::zeroOrderHold(t.vector(), u.matrix());
  }
  if (py::hasattr(inputs, "t") && py::hasattr(inputs, "u") && !py::isinstance<py::array>(inputs)) {
    const Vec t(inputs.attr("t"), "inputs.t");
    const Mat u(inputs.attr("u"), "inputs.u", t.size(), n);
    return ad::Input::zeroOrderHold(t.vector(), u.matrix());
  }
  if (PyCallable_Check(inputs.ptr())) {
    // The function is kept alive by the caller's reference for the whole (GIL-released) run; the
    // handle is copied without reference counting.
    const py::handle f = inputs;
    return ad::Input::callback([f, n](double t, const Eigen::VectorXd& x, Eigen::VectorXd& u) {
      py::gil_scoped_acquire gil;
      const py::object r = f(t, copyVector(x));
      u = Vec(r, "inputs(t, x) (the controller's torques)", n).map();
    });
  }
  const Mat table(inputs, "inputs (rows of t, u1..un)", -1, n + 1);
  return ad::Input::zeroOrderHold(table.map().col(0), table.map().rightCols(n));
}

// Pickled states (common.hpp, pickleState). The model travels as its JSON text (modelToJson is
// exact both ways).
py::tuple modelState(const ModelHandle& h) { return py::make_tuple(ad::modelToJson(*h.model).dump()); }
ModelPtr modelFromState(const py::tuple& state) {
  const py::tuple t = pickleState(state, 1, "Model");
  return std::make_shared<ModelHandle>(ad::modelFromJson(core::parseJsonText(t[0].cast<std::string>(), "model"), "model"));
}

std::string pathName(ad::DynamicsPath p) { return p == ad::DynamicsPath::Constraint ? "constraint" : "reduced"; }

py::tuple stepState(const StepHandle& s) {
  const ad::StepOptions& o = s.step.options();
  return py::make_tuple(s.model, methodName(o.method), pathName(o.path), o.friction_per_joint,
                        copyVector(s.step.parameters()));
}
std::shared_ptr<StepHandle> stepFromState(const py::tuple& state) {
  const py::tuple t = pickleState(state, 5, "DifferentiableStep");
  auto s = std::make_shared<StepHandle>(t[0].cast<ModelPtr>(),
                                        stepOptions(t[1].cast<std::string>(), t[2].cast<std::string>(), t[3].cast<bool>()));
  s->step.setParameters(Vec(t[4], "parameters", s->step.np()).map());
  return s;
}

py::tuple simulationLogState(const ad::SimulationLog& l) {
  return py::make_tuple(l.t, l.q, l.qd, l.u, l.stats.steps, l.stats.accepted, l.stats.rejected, l.stats.evaluations);
}
ad::SimulationLog simulationLogFromState(const py::tuple& state) {
  const py::tuple t = pickleState(state, 8, "SimulationLog");
  ad::SimulationLog l;
  l.t = t[0].cast<Eigen::VectorXd>();
  l.q = t[1].cast<Eigen::MatrixXd>();
  l.qd = t[2].cast<Eigen::MatrixXd>();
  l.u = t[3].cast<Eigen::MatrixXd>();
  l.stats = {t[4].cast<long>(), t[5].cast<long>(), t[6].cast<long>(), t[7].cast<long>()};
  return l;
}

// Model: loading, the JSON form, the parameters and a changed copy.
void bindModel(py::module_& m) {
  py::class_<ModelHandle, ModelPtr>(m, "Model", R"(An arm model: a serial chain of revolute joints and prism links (SI units).

Immutable: with_parameters() returns a changed copy. docs/formats.md gives the JSON format.)")
      .def_static(
          "load", [](py::object path) { return std::make_shared<ModelHandle>(ad::loadModel(pathArgument(path, "path"))); },
          py::arg("path"), "Loads and validates a model file (JSON). ValueError names the file, key and link.")
      .def_static(
          "from_json",
          [](py::object text) {
            const std::string s = py::isinstance<py::dict>(text) ? pythonToJsonText(text) : py::cast<std::string>(text);
            return std::make_shared<ModelHandle>(ad::modelFromJson(core::parseJsonText(s, "model"), "model"));
          },
          py::arg("text"), "A model from JSON text (or a dict in the same format).")
      .def_static(
          "default_arm", [] { return std::make_shared<ModelHandle>(ad::defaultArm()); },
          "The default 3-link arm (axes z, x, x; examples/models/arm3.json).")
      .def(
          "to_json", [](const ModelHandle& h) { return ad::modelToJson(*h.model).dump(2); },
          "The model as JSON text (from_json(to_json()) is exact).")
      .def(
          "to_dict", [](const ModelHandle& h) { return jsonToPython(ad::modelToJson(*h.model)); },
          "The model as a dict in the JSON format.")
      .def(
          "save", [](const ModelHandle& h, py::object path) { ad::saveModel(*h.model, pathArgument(path, "path")); },
          py::arg("path"), "Writes the model file (JSON), whole or not at all.")
      .def_property_readonly("name", [](const ModelHandle& h) { return h.model->name; })
      .def_property_readonly("nq", [](const ModelHandle& h) { return h.model->nq(); }, "Number of joints.")
      .def_property_readonly("nx", [](const ModelHandle& h) { return h.model->nx(); }, "State size 2 nq (q, qd).")
      .def_property_readonly("gravity", [](const ModelHandle& h) { return h.model->gravity; }, "m/s^2, along -z0.")
      .def_property_readonly(
          "densities",
          [](const ModelHandle& h) {
            Eigen::VectorXd d(h.model->nq());
            for (int i = 0; i < d.size(); ++i) d[i] = h.model->links[i].density;
            return copyVector(d);
          },
          "Link densities (kg/m^3), one per link (a copy).")
      .def_property_readonly(
          "masses",
          [](const ModelHandle& h) {
            Eigen::VectorXd d(h.model->nq());
            for (int i = 0; i < d.size(); ++i) d[i] = h.model->links[i].mass();
            return copyVector(d);
          },
          "Link masses (kg).")
      .def_property_readonly(
          "friction",
          [](const ModelHandle& h) {
            return copyVector(Eigen::Map<const Eigen::VectorXd>(h.model->friction.data(), h.model->friction.size()));
          },
          "Viscous friction k (N m s/rad): one shared entry or one per joint (a copy).")
      .def("with_parameters", &withParameters, py::arg("densities") = py::none(), py::arg("friction") = py::none(),
           "A copy with other densities (kg/m^3, one per link) and/or friction (N m s/rad: a number, or 1 or nq "
           "entries), validated.")
      .def(py::pickle(&modelState, &modelFromState))
      .def("__repr__", [](const ModelHandle& h) {
        return "<armopt.Model '" + h.model->name + "' with " + std::to_string(h.model->nq()) + " joints>";
      });
}

// The algorithms at one state: forward, constraint and inverse dynamics, the mass matrix, energies.
void bindRigidBodyAlgorithms(py::module_& m) {
  m.def(
      "forward_dynamics",
      [](const ModelHandle& h, py::object q, py::object qd, py::object u) {
        const int n = h.model->nq();
        const Vec Q(q, "q", n), QD(qd, "qd", n), U(u, "u", n);
        return intoNewArray(n, [&] { return ad::aba(*h.model, h.data(), Q.map(), QD.map(), U.map()); });
      },
      py::arg("model").none(false), py::arg("q"), py::arg("qd"), py::arg("u"),
      "Joint accelerations qdd (rad/s^2) of M(q) qdd + b(q, qd) = u - k qd at angles q (rad), velocities qd "
      "(rad/s) and torques u (N m), by the articulated-body algorithm (the fast path).");

  py::class_<ConstraintResult>(m, "ConstraintDynamics",
                               "Result of constraint_dynamics: qdd (rad/s^2), f (nq x 3, N), r (nq x 2, N m).")
      .def_readonly("qdd", &ConstraintResult::qdd, "Joint accelerations (rad/s^2).")
      .def_readonly("f", &ConstraintResult::f, "Row i: force of link i-1 on link i in frame i-1 (N).")
      .def_readonly("r", &ConstraintResult::r,
                    "Row i: S_i^T tau_i, the constraint torque about joint i's pin in frame i-1 (N m); S_i is the "
                    "reaction basis of docs/formats.md (Tables).")
      .def(py::pickle([](const ConstraintResult& r) { return py::make_tuple(r.qdd, r.f, r.r); },
                      [](const py::tuple& state) {
                        const py::tuple t = pickleState(state, 3, "ConstraintDynamics");
                        return ConstraintResult{t[0].cast<Eigen::VectorXd>(), t[1].cast<RowMatrixXd>(), t[2].cast<RowMatrixXd>()};
                      }));
  m.def(
      "constraint_dynamics",
      [](const ModelHandle& h, py::object q, py::object qd, py::object u) {
        const int n = h.model->nq();
        const Vec Q(q, "q", n), QD(qd, "qd", n), U(u, "u", n);
        ad::Data& d = h.data();
        ConstraintResult r;
        r.qdd = ad::constraintDynamics(*h.model, d, Q.map(), QD.map(), U.map());
        r.f.resize(n, 3);
        r.r.resize(n, 2);
        for (int i = 0; i < n; ++i) {
          r.f.row(i) = d.f[i].transpose();
          r.r.row(i) = d.r[i].transpose();
        }
        return r;
      },
      py::arg("model").none(false), py::arg("q"), py::arg("qd"), py::arg("u"),
      "The seed's constraint formulation F gamma = h: accelerations and every joint's reaction loads at q (rad), "
      "qd (rad/s), u (N m). Returns ConstraintDynamics (qdd, f, r).");
  m.def(
      "inverse_dynamics",
      [](const ModelHandle& h, py::object q, py::object qd, py::object qdd) {
        const int n = h.model->nq();
        const Vec Q(q, "q", n), QD(qd, "qd", n), A(qdd, "qdd", n);
        return intoNewArray(n, [&] { return ad::inverseDynamics(*h.model, h.data(), Q.map(), QD.map(), A.map()); });
      },
      py::arg("model").none(false), py::arg("q"), py::arg("qd"), py::arg("qdd"),
      "Motor torques u (N m) that give accelerations qdd (rad/s^2) at q (rad), qd (rad/s), friction included: "
      "u = M qdd + b + k qd (recursive Newton-Euler).");
  m.def(
      "mass_matrix",
      [](const ModelHandle& h, py::object q) {
        const Vec Q(q, "q", h.model->nq());
        Eigen::MatrixXd M;
        ad::massMatrix(*h.model, h.data(), Q.map(), M);
        return M;
      },
      py::arg("model").none(false), py::arg("q"), "Joint-space inertia M(q) (kg m^2), nq x nq, at q (rad).");

  py::class_<Energy>(m, "Energy", "Kinetic and potential energy (J); unpacks as (kinetic, potential).")
      .def_readonly("kinetic", &Energy::kinetic)
      .def_readonly("potential", &Energy::potential)
      .def_property_readonly("total", [](const Energy& e) { return e.kinetic + e.potential; })
      .def("__float__", [](const Energy& e) { return e.kinetic + e.potential; })
      .def(py::pickle([](const Energy& e) { return py::make_tuple(e.kinetic, e.potential); },
                      [](const py::tuple& state) {
                        const py::tuple t = pickleState(state, 2, "Energy");
                        return Energy{t[0].cast<double>(), t[1].cast<double>()};
                      }))
      .def("__iter__", [](const Energy& e) { return py::iter(py::make_tuple(e.kinetic, e.potential)); })
      .def("__repr__", [](const Energy& e) {
        return "Energy(kinetic=" + core::formatNumber(e.kinetic) + ", potential=" + core::formatNumber(e.potential) + ")";
      });
  m.def(
      "energy",
      [](const ModelHandle& h, py::object q, py::object qd) {
        const int n = h.model->nq();
        const Vec Q(q, "q", n), QD(qd, "qd", n);
        Energy e;
        e.kinetic = ad::kineticEnergy(*h.model, h.data(), Q.map(), QD.map());
        e.potential = ad::potentialEnergy(*h.model, h.data(), Q.map());
        return e;
      },
      py::arg("model").none(false), py::arg("q"), py::arg("qd"),
      "Kinetic energy sum(m|v|^2/2 + w'Jw/2) and potential energy sum(m g z) (J) at q (rad), qd (rad/s).");

  m.def(
      "kinetic_energy",
      [](const ModelHandle& h, py::object q, py::object qd) {
        const int n = h.model->nq();
        const Vec Q(q, "q", n), QD(qd, "qd", n);
        return ad::kineticEnergy(*h.model, h.data(), Q.map(), QD.map());
      },
      py::arg("model").none(false), py::arg("q"), py::arg("qd"), "Kinetic energy (J) at q (rad), qd (rad/s).");
  m.def(
      "potential_energy",
      [](const ModelHandle& h, py::object q) {
        return ad::potentialEnergy(*h.model, h.data(), Vec(q, "q", h.model->nq()).map());
      },
      py::arg("model").none(false), py::arg("q"), "Potential energy sum(m g z) (J) at q (rad).");
}

// Forward kinematics of the link frames and of body points.
void bindKinematics(py::module_& m) {
  py::class_<Kinematics>(m, "Kinematics", "Result of forward_kinematics (world frame 0, m, rad/s).")
      .def_readonly("rotations", &Kinematics::rotations, "(nq, 3, 3): R_i^0, link i's frame in the world.")
      .def_readonly("positions", &Kinematics::positions, "(nq, 3): o_i^0, link i's centre of mass (m).")
      .def_readonly("joint_positions", &Kinematics::joint_positions, "(nq, 3): joint i's location (m).")
      .def_readonly("angular_velocities", &Kinematics::angular_velocities,
                    "(nq, 3): omega of link i in frame i (rad/s); None without qd.")
      .def_readonly("velocities", &Kinematics::velocities,
                    "(nq, 3): velocity of link i's centre of mass in frame i (m/s); None without qd.")
      .def(py::pickle(
          [](const Kinematics& k) {
            return py::make_tuple(k.rotations, k.positions, k.joint_positions, k.angular_velocities, k.velocities);
          },
          [](const py::tuple& state) {
            const py::tuple t = pickleState(state, 5, "Kinematics");
            return Kinematics{t[0], t[1], t[2], t[3], t[4]};
          }));
  m.def(
      "forward_kinematics",
      [](const ModelHandle& h, py::object q, py::object qd) {
        const int n = h.model->nq();
        const Vec Q(q, "q", n);
        std::optional<Vec> QD;
        if (!qd.is_none()) QD.emplace(qd, "qd", n);
        // Every Python object first: an allocation may run Python code (a collection) that lets
        // another thread use this model's workspace, so it is used only after them.
        Kinematics k;
        py::array_t<double> rotations({n, 3, 3}), positions({n, 3}), joints({n, 3}), omega({n, 3}), velocity({n, 3});
        ad::Data& d = h.data();
        if (QD)
          ad::forwardKinematics(*h.model, d, Q.map(), QD->map());
        else
          ad::forwardKinematics(*h.model, d, Q.map());
        auto R = rotations.mutable_unchecked<3>();
        auto o = positions.mutable_unchecked<2>();
        auto j = joints.mutable_unchecked<2>();
        for (int i = 0; i < n; ++i) {
          const Eigen::Vector3d ji = ad::jointPosition(*h.model, d, i);
          for (int a = 0; a < 3; ++a) {
            o(i, a) = d.o_in0[i][a];
            j(i, a) = ji[a];
            for (int b = 0; b < 3; ++b) R(i, a, b) = d.R_in0[i](a, b);
          }
        }
        k.rotations = rotations;
        k.positions = positions;
        k.joint_positions = joints;
        if (QD) {
          auto w = omega.mutable_unchecked<2>();
          auto v = velocity.mutable_unchecked<2>();
          for (int i = 0; i < n; ++i)
            for (int a = 0; a < 3; ++a) {
              w(i, a) = d.w[i][a];
              v(i, a) = d.v[i][a];
            }
          k.angular_velocities = omega;
          k.velocities = velocity;
        }
        return k;
      },
      py::arg("model").none(false), py::arg("q"), py::arg("qd") = py::none(),
      "Link frames, centres of mass and joint locations at q (rad); with qd (rad/s) also link velocities.");
  m.def(
      "body_point",
      [](const ModelHandle& h, py::object q, int link, py::object point) {
        const int n = h.model->nq();
        if (link < 0 || link >= n)
          throw py::index_error("link: expected 0 .. " + std::to_string(n - 1) + " (0-based), got " + std::to_string(link));
        const Vec Q(q, "q", n), P(point, "point", 3);
        return intoNewArray(3, [&] {
          ad::forwardKinematics(*h.model, h.data(), Q.map());
          return Eigen::Vector3d(ad::bodyPoint(h.data(), link, Eigen::Vector3d(P.map())));
        });
      },
      py::arg("model").none(false), py::arg("q"), py::arg("link"), py::arg("point"),
      "World position (m) of a point fixed in link `link` (0-based), given in that link's frame (m, from its "
      "centre of mass), at q (rad).");
}

// DifferentiableStep: f, one RK4 step and their Jacobians.
void bindStep(py::module_& m) {
  py::class_<StepHandle, std::shared_ptr<StepHandle>>(m, "DifferentiableStep", R"(The arm's dynamics as a differentiable function.

f(x, u) = (qd, qdd) with x = (q, qd) (rad, rad/s) and u (N m); Phi(x, u, h) one RK4 step of h
seconds with u held; their Jacobians in x, u and the parameters p = (densities, friction).
method: "jet" (exact, ceres::Jet through the RNEA identity; the default here), "central",
"forward" (differences) or "jet-direct". Not shared between threads: each thread makes its own.)")
      .def(py::init([](ModelPtr model, const std::string& method, const std::string& path, bool per_joint) {
             return std::make_shared<StepHandle>(std::move(model), stepOptions(method, path, per_joint));
           }),
           py::arg("model").none(false), py::arg("method") = "jet", py::arg("path") = "reduced",
           py::arg("friction_per_joint") = false)
      .def_property_readonly("model", [](const StepHandle& s) { return s.model; })
      .def_property_readonly("method", [](const StepHandle& s) { return methodName(s.step.options().method); })
      .def_property_readonly("nq", [](const StepHandle& s) { return s.step.nq(); })
      .def_property_readonly("nx", [](const StepHandle& s) { return s.step.nx(); })
      .def_property_readonly("nu", [](const StepHandle& s) { return s.step.nu(); })
      .def_property_readonly("np", [](const StepHandle& s) { return s.step.np(); },
                             "Number of parameters: densities, then friction entries.")
      .def_property(
          "parameters", [](const StepHandle& s) { return copyVector(s.step.parameters()); },
          [](StepHandle& s, py::object p) { s.step.setParameters(Vec(p, "parameters", s.step.np()).map()); },
          "p = (densities kg/m^3, friction N m s/rad) used by every call (the model is not changed).")
      .def(
          "nominal_parameters", [](const StepHandle& s) { return copyVector(s.step.nominalParameters()); },
          "The model's p in this step's layout.")
      .def(
          "f",
          [](StepHandle& s, py::object x, py::object u) {
            const Vec X(x, "x", s.step.nx()), U(u, "u", s.step.nu());
            Eigen::VectorXd xdot(s.step.nx());
            s.step.dynamics(X.map(), U.map(), xdot);
            return xdot;
          },
          py::arg("x"), py::arg("u"), "xdot = f(x, u) (rad/s, rad/s^2).")
      .def(
          "jacobian",
          [](StepHandle& s, py::object x, py::object u) {
            const int nx = s.step.nx(), nu = s.step.nu();
            const Vec X(x, "x", nx), U(u, "u", nu);
            Eigen::VectorXd xdot(nx);
            Eigen::MatrixXd A(nx, nx), B(nx, nu);
            s.step.jacobian(X.map(), U.map(), xdot, A, B);
            return py::make_tuple(std::move(xdot), std::move(A), std::move(B));
          },
          py::arg("x"), py::arg("u"), "(xdot, A = df/dx (nx x nx), B = df/du (nx x nu)).")
      .def(
          "parameter_jacobian",
          [](StepHandle& s, py::object x, py::object u) {
            const int nx = s.step.nx();
            const Vec X(x, "x", nx), U(u, "u", s.step.nu());
            Eigen::VectorXd xdot(nx);
            Eigen::MatrixXd P(nx, s.step.np());
            s.step.parameterJacobian(X.map(), U.map(), xdot, P);
            return py::make_tuple(std::move(xdot), std::move(P));
          },
          py::arg("x"), py::arg("u"), "(xdot, P = df/dp (nx x np)).")
      .def(
          "step",
          [](StepHandle& s, py::object x, py::object u, double h) {
            requireStepLength(h);
            const Vec X(x, "x", s.step.nx()), U(u, "u", s.step.nu());
            Eigen::VectorXd next(s.step.nx());
            s.step.step(X.map(), U.map(), h, next);
            return next;
          },
          py::arg("x"), py::arg("u"), py::arg("h"), "x+ = Phi(x, u, h): one RK4 step of h seconds, u held.")
      .def(
          "step_jacobian",
          [](StepHandle& s, py::object x, py::object u, double h, bool parameters) {
            requireStepLength(h);
            const int nx = s.step.nx(), nu = s.step.nu();
            const Vec X(x, "x", nx), U(u, "u", nu);
            Eigen::VectorXd next(nx);
            Eigen::MatrixXd Px(nx, nx), Pu(nx, nu);
            if (!parameters) {
              s.step.stepJacobian(X.map(), U.map(), h, next, Px, Pu);
              return py::make_tuple(std::move(next), std::move(Px), std::move(Pu));
            }
            Eigen::MatrixXd Pp(nx, s.step.np());
            s.step.stepJacobian(X.map(), U.map(), h, next, Px, Pu, Pp);
            return py::make_tuple(std::move(next), std::move(Px), std::move(Pu), std::move(Pp));
          },
          py::arg("x"), py::arg("u"), py::arg("h"), py::arg("parameters") = false,
          "(x+, Phi_x, Phi_u) of one RK4 step of h seconds, and Phi_p (nx x np) with parameters=True.")
      .def(py::pickle(&stepState, &stepFromState));  // the model, the options and p; a new workspace
}

// simulate and its log.
void bindSimulation(py::module_& m) {
  py::class_<ad::SimulationLog>(m, "SimulationLog", "A simulated run: one row per sample (read-only arrays).")
      .def_readonly("t", &ad::SimulationLog::t, "Sample times (s).")
      .def_readonly("q", &ad::SimulationLog::q, "samples x nq angles (rad), noise included.")
      .def_readonly("qd", &ad::SimulationLog::qd, "samples x nq velocities (rad/s), noise included.")
      .def_readonly("u", &ad::SimulationLog::u, "samples x nq torques in force at each sample (N m).")
      .def_property_readonly("samples", &ad::SimulationLog::samples)
      .def_property_readonly("joints", &ad::SimulationLog::joints)
      .def_property_readonly("steps", [](const ad::SimulationLog& l) { return l.stats.steps; },
                             "Integrator steps taken.")
      .def("__len__", &ad::SimulationLog::samples)
      .def(
          "to_csv", [](const ad::SimulationLog& l, py::object path) { ad::writeSimulationLog(pathArgument(path, "path"), l); },
          py::arg("path"), "Writes t, q1..qn, qd1..qdn, u1..un (17 digits), whole or not at all.")
      .def(py::pickle(&simulationLogState, &simulationLogFromState));

  m.def(
      "simulate",
      [](const ModelHandle& h, py::object x0, double duration, double rate, py::object inputs, double rtol,
         double noise_q, double noise_qd, std::uint64_t seed, const std::string& integrator) {
        const int n = h.model->nq();
        const Vec X0(x0, "x0", 2 * n);
        const ad::Input input = simulationInput(inputs, n);
        ad::SimulateOptions o;
        if (!(rtol >= 1e-15 && rtol < 1.0))
          throw py::value_error("rtol: must be in [1e-15, 1), got " + core::formatNumber(rtol));
        o.rtol = rtol;
        o.atol = rtol * 1e-2;  // as `armopt simulate` (apps/commands/cmd_simulate.cpp)
        o.sigma_q = noise_q;
        o.sigma_qd = noise_qd;
        o.seed = seed;
        if (integrator == "rk4")
          o.integrator = ad::IntegratorKind::RungeKutta4;
        else if (integrator != "dopri5")
          throw py::value_error("integrator: expected \"dopri5\" or \"rk4\", got \"" + integrator + "\"");
        const Eigen::VectorXd x = X0.vector();
        py::gil_scoped_release release;
        return ad::simulate(*h.model, x, input, duration, rate, o);
      },
      py::arg("model").none(false), py::arg("x0"), py::arg("duration"), py::arg("rate"), py::arg("inputs") = py::none(),
      py::arg("rtol") = 1e-10, py::arg("noise_q") = 0.0, py::arg("noise_qd") = 0.0, py::arg("seed") = 0,
      py::arg("integrator") = "dopri5",
      R"(Simulates from x0 = (q, qd) (rad, rad/s) for `duration` s, sampled at `rate` Hz, as `armopt simulate`.

inputs: None (u = 0); a CSV path (t, u1..un); (times, torques) with torques samples x nq; an
array whose rows are (t, u1..un); an object with .t and .u (a SimulationLog, an excitation); or
a callable u = f(t, x) at the true state (continuous; slower: one Python call per evaluation).
Tables are held from each row to the next. DOPRI5 at rtol (atol = rtol / 100); noise_q (rad) and
noise_qd (rad/s) are iid Gaussian added to the record (seeded). The GIL is released.)");
  m.def("sample_times", &ad::sampleTimes, py::arg("duration"), py::arg("rate"),
        "t_k = k / rate (s), k = 0 .. floor(duration rate + 1e-9), the last exactly duration when it falls on one.");
}

}  // namespace

void bindDynamics(py::module_& m) {
  bindModel(m);
  bindRigidBodyAlgorithms(m);
  bindKinematics(m);
  bindStep(m);
  bindSimulation(m);
}

}  // namespace armopt::python
