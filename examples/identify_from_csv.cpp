// Identify link densities and viscous friction from a logged run, with standard errors.
//
//   identify_from_csv [MODEL.json [LOG.csv [FIT.json]]]
//
// MODEL: the nominal model (default: examples/models/arm3.json), the start of the fit and the
// values of whatever is not fitted. LOG: columns t, q1..qn, u1..un and optionally qd1..qdn, u held
// from each row to the next (docs/formats.md). When LOG (default identify_demo_log.csv) does not
// exist, the example first records one there: a run of an
// arm whose densities and friction differ from the model's (x1.1, x0.9, x1.1; k 0.35), 10 s at
// 100 Hz under sum-of-sines torques, with noise of 1 mrad on the angles and 10 mrad/s on the
// velocities. FIT (default fit.json): the fit JSON of `armopt identify`.
//
// The same as `armopt identify --model MODEL --log LOG --out FIT`, from C++.
#include "armopt/identification/fit_file.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/simulate.hpp"
#include "armopt/identification/estimator.hpp"
#include "armopt/identification/log.hpp"

#include <cmath>
#include <exception>
#include <filesystem>
#include <iostream>
#include <string>

namespace ad = armopt::dynamics;
namespace ai = armopt::identification;

namespace {

// A log of a "true" arm that differs from `nominal`, as an experiment would record it.
void recordDemoLog(const ad::Model& nominal, const std::string& path) {
  ad::Model truth = nominal;
  const double factor[] = {1.1, 0.9, 1.1};
  for (int i = 0; i < truth.nq(); ++i) truth.links[i].density *= factor[i % 3];
  truth.friction = {0.35};
  const Eigen::VectorXd t = ad::sampleTimes(10.0, 100.0);
  Eigen::MatrixXd u(t.size(), truth.nq());
  for (Eigen::Index k = 0; k < t.size(); ++k)
    for (int i = 0; i < truth.nq(); ++i) {
      const double s = t[k], w = 1.3 + 0.6 * i;
      const double amplitude = i == 1 ? 8.0 : (i == 0 ? 6.0 : 3.0);
      u(k, i) = amplitude * (std::sin(w * s + 0.3 * i) + 0.6 * std::sin(2.8 * w * s + 1.1) + 0.3 * std::sin(6.1 * w * s));
    }
  ad::SimulateOptions o;
  o.rtol = 1e-12;
  o.atol = 1e-14;
  o.sigma_q = 1e-3;
  o.sigma_qd = 1e-2;
  Eigen::VectorXd x0 = Eigen::VectorXd::Zero(truth.nx());
  if (truth.nq() > 1) x0[1] = -1.2;
  ad::writeSimulationLog(path, ad::simulate(truth, x0, ad::Input::zeroOrderHold(t, u), 10.0, 100.0, o));
  std::cout << "recorded a demo log in " << path << " (truth: densities x1.1, x0.9, x1.1 of the model's, k 0.35)\n\n";
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const std::string model_path = argc > 1 ? argv[1] : std::string(ARMOPT_EXAMPLES_DIR) + "/models/arm3.json";
    const std::string log_path = argc > 2 ? argv[2] : "identify_demo_log.csv";
    const std::string fit_path = argc > 3 ? argv[3] : "fit.json";
    const ad::Model model = ad::loadModel(model_path);
    if (!std::filesystem::exists(log_path)) recordDemoLog(model, log_path);

    // Read the log (refused with the line number if anything is off) and fit every density and
    // one friction coefficient shared by the joints, the noise level estimated from the residuals.
    const ai::Log log = ai::readLog(log_path, model.nq());
    const ai::FitSpec spec = ai::FitSpec::parse("densities,friction", model.nq());
    ai::EstimatorOptions options;  // e.g. options.sigma_q = 1e-3; options.loss = ai::Loss::Huber;
    const ai::FitResult fit = ai::identify(model, log, spec, options);

    const armopt::identification::FitContext context{model_path, log_path, options.loss};
    std::cout << armopt::identification::fitReport(fit, log, context);
    armopt::identification::writeFitFile(fit_path, fit, log, context);
    std::cout << "wrote " << fit_path << "\n";

    // The fitted model, for simulation or control design: fit.model.
    ad::saveModel(fit.model, "fitted_model.json");
    std::cout << "wrote fitted_model.json\n";
    return fit.converged ? 0 : 2;
  } catch (const std::exception& e) {
    std::cerr << "identify_from_csv: " << e.what() << std::endl;
    return 1;
  }
}
