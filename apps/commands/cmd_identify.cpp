// `armopt identify --model M --log L.csv [--fit friction,densities] [--sigma-q s] [--sigma-qd s]
//  [--loss huber] [--out fit.json] [--json]`
//
// Estimates the named parameters (the rest stays at the model's values) from a log with columns
// t, q1..qn, u1..un and optionally qd1..qdn (u held from each row to the next), with standard
// errors, correlations and warnings for what the log does not excite (identification/estimator.hpp).
// Prints a table (or with --json the fit JSON) and writes the fit JSON with --out.
#include "armopt/app/command.hpp"
#include "armopt/identification/fit_file.hpp"
#include "armopt/core/io.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/identification/estimator.hpp"
#include "armopt/identification/log.hpp"

#include <glog/logging.h>

#include <cmath>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>

namespace {

namespace ai = armopt::identification;
namespace ad = armopt::dynamics;

struct IdentifyCliOptions {
  std::string model;
  std::string log;
  std::string columns;
  std::string fit = "friction,densities";
  double sigma_q = 0.0;
  double sigma_qd = 0.0;
  std::string loss = "squared";
  std::string out;
};

int runIdentify(const IdentifyCliOptions& o, const CLI::App& sub, const armopt::app::GlobalOptions& global) {
  // Everything is checked before the fit starts, and nothing is written unless it ends.
  const bool sigma_q_given = sub.count("--sigma-q") > 0, sigma_qd_given = sub.count("--sigma-qd") > 0;
  if (sigma_q_given) armopt::app::requirePositive(o.sigma_q, "--sigma-q", "rad");
  if (sigma_qd_given) armopt::app::requirePositive(o.sigma_qd, "--sigma-qd", "rad/s");
  ai::EstimatorOptions options;
  try {
    options.loss = ai::lossFromString(o.loss);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("--loss: ") + e.what());
  }
  if (!o.out.empty()) armopt::app::requireOutputPath(o.out, "--out");
  armopt::app::requireDistinctFiles({{"--model", o.model}, {"--log", o.log}}, {{"--out", o.out}});
  const ad::Model model = ad::loadModel(o.model);
  const ai::FitSpec spec = ai::FitSpec::parse(o.fit, model.nq());
  const ai::Log log = ai::readLog(o.log, model.nq(), armopt::app::csvOptions(o.columns));
  if (sigma_qd_given && !log.hasVelocities())
    throw std::invalid_argument("--sigma-qd: " + o.log + " has no velocity columns (qd1..qd" +
                                std::to_string(model.nq()) + ")");
  options.sigma_q = sigma_q_given ? o.sigma_q : 0.0;
  // Ceres reports through glog on stderr (e.g. a rank-deficient covariance, which the fit turns
  // into a warning of its own); the command keeps stderr for its one line on failure.
  FLAGS_minloglevel = google::GLOG_FATAL;
  options.sigma_qd = sigma_qd_given ? o.sigma_qd : 0.0;

  const ai::FitResult fit = ai::identify(model, log, spec, options);
  const armopt::identification::FitContext context{o.model, o.log, options.loss};
  if (!o.out.empty()) armopt::identification::writeFitFile(o.out, fit, log, context);
  if (global.json) {
    armopt::app::printJson(armopt::identification::fitToJson(fit, log, context));
  } else {
    std::cout << armopt::identification::fitReport(fit, log, context);
    if (!o.out.empty()) std::cout << "wrote " << o.out << "\n";
    std::cout << std::flush;
  }
  return 0;
}

std::function<int()> setupIdentify(CLI::App& parent, armopt::app::GlobalOptions& global) {
  auto o = std::make_shared<IdentifyCliOptions>();
  CLI::App* sub = parent.add_subcommand(
      "identify",
      "Estimate link densities and viscous friction from a log (t, q, [qd,] u), with standard errors and "
      "warnings for what the log does not excite");
  sub->add_option("--model", o->model, "model file (JSON, SI units): the start, and the values not fitted")
      ->required()
      ->type_name("M.json");
  sub->add_option("--log", o->log,
                  "log (CSV): columns t, q1..qn (rad), u1..un (N m), optionally qd1..qdn (rad/s); u held from "
                  "each row to the next")
      ->required()
      ->type_name("L.csv");
  sub->add_option("--fit", o->fit,
                  "what to estimate, comma-separated: friction (one k for every joint), friction:per-joint, "
                  "densities, density1, density2, ...; the rest stays at the model's values")
      ->capture_default_str()
      ->type_name("NAMES");
  sub->add_option("--sigma-q", o->sigma_q,
                  "noise level of the logged angles (rad): weights the residuals; estimated from them when "
                  "not given (and the covariance scaled by the residual variance)")
      ->type_name("SIGMA");
  sub->add_option("--sigma-qd", o->sigma_qd, "noise level of the logged velocities (rad/s), as --sigma-q")
      ->type_name("SIGMA");
  sub->add_option("--loss", o->loss, "squared, or huber (robust to outliers)")
      ->capture_default_str()
      ->type_name("LOSS");
  sub->add_option("--out", o->out, "the fit (JSON), written whole or not at all")->type_name("fit.json");
  armopt::app::addColumnsOption(*sub, o->columns);
  armopt::app::addJsonFlag(*sub, global);
  return [o, sub, &global] { return runIdentify(*o, *sub, global); };
}

}  // namespace

ARMOPT_REGISTER_COMMAND("identify", setupIdentify);
