// `armopt linearize --model M --x .. --u .. [--dt h] [--method central|forward|jet] [--json]`
//
// A = df/dx, B = df/du of the continuous dynamics xdot = f(x, u), x = (q, qd), or with --dt of one
// classical RK4 step x+ = Phi(x, u, h) with u held (DifferentiableStep). With --json:
// {"A": [[row], ...], "B": [[row], ...]}, every number with 17 significant digits.
#include "armopt/app/command.hpp"
#include "armopt/core/io.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/step.hpp"

#include <cstdio>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

namespace ad = armopt::dynamics;

struct LinearizeOptions {
  std::string model;
  std::string x;
  std::string u;
  double dt = 0.0;
  bool dt_given = false;
  std::string method = "central";
};

nlohmann::json rowsOf(const Eigen::MatrixXd& M) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index r = 0; r < M.rows(); ++r) {
    std::vector<double> row(M.cols());
    for (Eigen::Index c = 0; c < M.cols(); ++c) row[c] = M(r, c);
    rows.push_back(std::move(row));
  }
  return rows;
}

void printMatrix(const std::string& title, const Eigen::MatrixXd& M) {
  std::cout << title << " (" << M.rows() << " x " << M.cols() << "):\n";
  char buf[32];
  for (Eigen::Index r = 0; r < M.rows(); ++r) {
    std::cout << " ";
    for (Eigen::Index c = 0; c < M.cols(); ++c) {
      std::snprintf(buf, sizeof buf, " %16.9e", M(r, c));
      std::cout << buf;
    }
    std::cout << "\n";
  }
}

int runLinearize(const LinearizeOptions& o, const armopt::app::GlobalOptions& global) {
  ad::DerivativeMethod method;
  try {
    method = ad::derivativeMethodFromString(o.method);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("--method: ") + e.what());
  }
  if (o.dt_given) armopt::app::requirePositive(o.dt, "--dt", "seconds");

  const ad::Model model = ad::loadModel(o.model);
  const int n = model.nq();
  const Eigen::VectorXd x = armopt::core::parseNumberList(o.x, "--x");
  if (x.size() != model.nx())
    throw std::invalid_argument("--x: expected " + std::to_string(model.nx()) + " numbers (q1..q" + std::to_string(n) +
                                ", qd1..qd" + std::to_string(n) + ") for the " + std::to_string(n) +
                                "-joint model " + o.model + ", got " + std::to_string(x.size()));
  const Eigen::VectorXd u = armopt::core::parseNumberList(o.u, "--u");
  if (u.size() != n)
    throw std::invalid_argument("--u: expected " + std::to_string(n) + " numbers (u1..u" + std::to_string(n) +
                                ") for the " + std::to_string(n) + "-joint model " + o.model + ", got " +
                                std::to_string(u.size()));

  ad::StepOptions options;
  options.method = method;
  ad::DifferentiableStep step(model, options);
  Eigen::VectorXd value(model.nx());
  Eigen::MatrixXd A(model.nx(), model.nx());
  Eigen::MatrixXd B(model.nx(), n);
  if (o.dt_given)
    step.stepJacobian(x, u, o.dt, value, A, B);
  else
    step.jacobian(x, u, value, A, B);
  if (!A.allFinite() || !B.allFinite() || !value.allFinite())
    throw std::runtime_error("the dynamics or their derivatives are not finite at this state");

  if (global.json) {
    armopt::app::printJson({{"A", rowsOf(A)}, {"B", rowsOf(B)}});
  } else {
    std::cout << (o.dt_given ? "one RK4 step x+ = Phi(x, u, h), h = " + armopt::core::formatNumber(o.dt) + " s"
                             : std::string("continuous dynamics xdot = f(x, u)"))
              << ", x = (q, qd), derivatives by " << o.method << "\n";
    std::cout << (o.dt_given ? "x+ = [" : "xdot = [");
    for (Eigen::Index i = 0; i < value.size(); ++i) std::cout << (i ? ", " : "") << armopt::core::formatNumber(value[i]);
    std::cout << "]\n";
    printMatrix(o.dt_given ? "A = dPhi/dx" : "A = df/dx", A);
    printMatrix(o.dt_given ? "B = dPhi/du" : "B = df/du", B);
    std::cout << std::flush;
  }
  return 0;
}

std::function<int()> setupLinearize(CLI::App& parent, armopt::app::GlobalOptions& global) {
  auto o = std::make_shared<LinearizeOptions>();
  CLI::App* sub = parent.add_subcommand(
      "linearize",
      "Jacobians A = df/dx, B = df/du of the dynamics xdot = f(x, u) at a point, or of one RK4 step with --dt");
  sub->add_option("--model", o->model, "model file (JSON, SI units)")->required()->type_name("M.json");
  sub->add_option("--x", o->x, "state q1..qn,qd1..qdn: comma-separated, rad and rad/s")
      ->required()
      ->type_name("\"q..,qd..\"");
  sub->add_option("--u", o->u, "torques u1..un: comma-separated, N m")->required()->type_name("\"u..\"");
  sub->add_option_function<double>(
         "--dt",
         [o](const double& h) {
           o->dt = h;
           o->dt_given = true;
         },
         "linearize one classical RK4 step x+ = Phi(x, u, h) of this length (s), u held, instead of f")
      ->type_name("h");
  sub->add_option("--method", o->method,
                  "derivatives: central (central differences, ~1e-11 relative), forward (~1e-8), jet (exact, "
                  "automatic differentiation) or jet-direct (exact, a slower cross-check)")
      ->capture_default_str()
      ->type_name("METHOD");
  armopt::app::addJsonFlag(*sub, global);
  sub->footer("With --json: {\"A\": [[row], ...], \"B\": [[row], ...]} (17 significant digits).\n");
  return [o, &global] { return runLinearize(*o, global); };
}

}  // namespace

ARMOPT_REGISTER_COMMAND("linearize", setupLinearize);
