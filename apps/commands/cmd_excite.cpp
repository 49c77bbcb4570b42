// `armopt excite --model M --duration T --rate HZ [--bounds-u ..] [--bounds-qd ..] [--x0 ..]
//  [--fit NAMES] [--sigma-q s] [--sigma-qd s] [--harmonics L] [--starts K] [--evaluations N]
//  [--max-seconds S] [--criterion d|a] [--seed N] [--baseline-out B.csv] --out U.csv [--json]`
//
// Designs the torques of the next identification experiment (identification/excite.hpp): a
// Fourier series per joint within the torque and velocity limits that minimises the predicted
// uncertainty of the parameters, optimised from several starts. Writes an inputs CSV (t, u1..un)
// that `armopt simulate --inputs` replays, and reports the predicted standard errors against a
// plain sum-of-sines input of the same bounds.
#include "armopt/app/command.hpp"
#include "armopt/core/io.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/identification/excite.hpp"
#include "armopt/identification/parameters.hpp"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

namespace ai = armopt::identification;
namespace ad = armopt::dynamics;

struct ExciteCliOptions {
  std::string model;
  double duration = 0.0;
  double rate = 0.0;
  std::string bounds_u;
  std::string bounds_qd;
  std::string x0;
  std::string fit = "friction,densities";
  double sigma_q = 1e-3;
  double sigma_qd = 0.0;
  int harmonics = 3;
  int starts = ai::ExcitationOptions{}.starts;
  int evaluations = ai::ExcitationOptions{}.max_evaluations;
  double max_seconds = ai::ExcitationOptions{}.max_seconds;
  std::string criterion = "d";
  std::uint64_t seed = 0;
  std::string out;
  std::string baseline_out;
};

// "U" (every joint +-U), "U1,..,Un" (+-U_i) or "lo1,hi1,..,lon,hin".
Eigen::MatrixXd parseBounds(const std::string& text, int n, const std::string& option) {
  const Eigen::VectorXd v = armopt::core::parseNumberList(text, option);
  Eigen::MatrixXd b(n, 2);
  if (v.size() == 1 || v.size() == n) {
    for (int i = 0; i < n; ++i) {
      const double h = v.size() == 1 ? v[0] : v[i];
      if (!(h > 0.0)) throw std::invalid_argument(option + ": a symmetric bound must be > 0, got " + armopt::core::formatNumber(h));
      b.row(i) << -h, h;
    }
  } else if (v.size() == 2 * n) {
    for (int i = 0; i < n; ++i) {
      b.row(i) << v[2 * i], v[2 * i + 1];
      if (!(b(i, 1) > b(i, 0)))
        throw std::invalid_argument(option + ": joint " + std::to_string(i + 1) + " needs lo < hi, got [" +
                                    armopt::core::formatNumber(b(i, 0)) + ", " + armopt::core::formatNumber(b(i, 1)) + "]");
    }
  } else {
    throw std::invalid_argument(option + ": expected 1, " + std::to_string(n) + " (symmetric) or " +
                                std::to_string(2 * n) + " (lo,hi per joint) numbers, got " + std::to_string(v.size()));
  }
  return b;
}

std::string pct(double std, double value) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g %%", 100.0 * std / std::abs(value));
  return buf;
}

using armopt::core::shortNumber;

std::string padTo(std::string s, std::size_t w, bool right = true) {
  if (s.size() < w) s = right ? std::string(w - s.size(), ' ') + s : s + std::string(w - s.size(), ' ');
  return s;
}

std::vector<std::string> inputColumns(int n) {
  std::vector<std::string> names{"t"};
  for (int i = 1; i <= n; ++i) {
    std::string c("u");
    c += std::to_string(i);
    names.push_back(c);
  }
  return names;
}

int runExcite(const ExciteCliOptions& o, const CLI::App& sub, const armopt::app::GlobalOptions& global) {
  armopt::app::requirePositive(o.duration, "--duration", "seconds");
  armopt::app::requirePositive(o.rate, "--rate", "samples per second (Hz)");
  armopt::app::requirePositive(o.sigma_q, "--sigma-q", "rad");
  if (sub.count("--sigma-qd")) armopt::app::requirePositive(o.sigma_qd, "--sigma-qd", "rad/s");
  if (o.harmonics < 1 || o.harmonics > 50) throw std::invalid_argument("--harmonics: must be in 1..50");
  if (o.starts < 1) throw std::invalid_argument("--starts: must be >= 1");
  if (o.evaluations < 1) throw std::invalid_argument("--evaluations: must be >= 1");
  if (!(o.max_seconds >= 0.0)) throw std::invalid_argument("--max-seconds: must be >= 0 (0: no time limit)");
  ai::ExcitationCriterion criterion{};
  try {
    criterion = ai::excitationCriterionFromString(o.criterion);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("--criterion: ") + e.what());
  }
  armopt::app::requireOutputPath(o.out, "--out");
  if (!o.baseline_out.empty()) armopt::app::requireOutputPath(o.baseline_out, "--baseline-out");
  armopt::app::requireDistinctFiles({{"--model", o.model}}, {{"--out", o.out}, {"--baseline-out", o.baseline_out}});

  const ad::Model model = ad::loadModel(o.model);
  const int n = model.nq();
  ai::ExcitationOptions e;
  e.duration = o.duration;
  e.rate = o.rate;
  if (!o.bounds_u.empty()) e.bounds_u = parseBounds(o.bounds_u, n, "--bounds-u");
  if (!o.bounds_qd.empty()) e.bounds_qd = parseBounds(o.bounds_qd, n, "--bounds-qd");
  if (!o.x0.empty()) {
    e.x0 = armopt::core::parseNumberList(o.x0, "--x0");
    if (e.x0.size() != 2 * n)
      throw std::invalid_argument("--x0: expected " + std::to_string(2 * n) + " numbers (q1..q" + std::to_string(n) +
                                  ", qd1..qd" + std::to_string(n) + "), got " + std::to_string(e.x0.size()));
  }
  e.fit = ai::FitSpec::parse(o.fit, n);
  e.sigma_q = o.sigma_q;
  e.sigma_qd = sub.count("--sigma-qd") ? o.sigma_qd : 0.0;
  e.harmonics = o.harmonics;
  e.starts = o.starts;
  e.max_evaluations = o.evaluations;
  e.max_seconds = o.max_seconds;
  e.criterion = criterion;
  e.seed = o.seed;

  const ai::ExcitationResult r = ai::designExcitation(model, e);
  if (!r.feasible)
    throw std::runtime_error("no input within the velocity limits was found (even 1/64 of the torque bounds moves "
                             "the arm too fast from its start): widen --bounds-qd or lower --bounds-u");
  Eigen::MatrixXd table(r.t.size(), n + 1);
  table.col(0) = r.t;
  table.rightCols(n) = r.u;
  armopt::core::writeCsv(o.out, inputColumns(n), table);
  if (!o.baseline_out.empty()) {
    table.rightCols(n) = r.baseline_u;
    armopt::core::writeCsv(o.baseline_out, inputColumns(n), table);
  }
  const Eigen::VectorXd x0 = e.x0.size() ? e.x0 : ai::restState(model);

  if (global.json) {
    auto vec = [](const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); };
    nlohmann::json j{{"out", o.out},
                     {"parameters", r.parameters},
                     {"model_values", vec(r.model_value)},
                     {"predicted_std", vec(r.predicted_std)},
                     {"baseline_std", vec(r.baseline_std)},
                     {"criterion", o.criterion},
                     {"log_det", r.log_det},
                     {"baseline_log_det", r.baseline_log_det},
                     {"baseline_scale", r.baseline_scale},
                     {"max_velocity_ratio", r.max_velocity_ratio},
                     {"feasible", r.feasible},
                     {"x0", vec(x0)},
                     {"samples", r.t.size()},
                     {"evaluations", r.evaluations},
                     {"velocity_checks", r.velocity_checks},
                     {"starts", r.starts},
                     {"solve_seconds", r.solve_seconds}};
    if (!o.baseline_out.empty()) j["baseline_out"] = o.baseline_out;
    armopt::app::printJson(j);
  } else {
    std::cout << "designed " << armopt::core::formatNumber(o.duration) << " s of torques for " << model.name << " at "
              << armopt::core::formatNumber(o.rate) << " Hz (" << o.harmonics << " harmonics per joint, " << r.starts
              << " starts, " << r.evaluations << " evaluations, " << shortNumber(r.solve_seconds) << " s)\n"
              << "start x0 =";
    for (Eigen::Index i = 0; i < x0.size(); ++i) std::cout << (i ? ", " : " ") << shortNumber(x0[i]);
    std::cout << "\npredicted standard errors (initial state unknown, sigma_q " << shortNumber(o.sigma_q) << " rad"
              << (e.sigma_qd > 0.0 ? ", sigma_qd " + shortNumber(e.sigma_qd) + " rad/s" : std::string(", angles only"))
              << "):\n"
              << padTo("parameter", 12, false) << padTo("model", 12) << padTo("designed", 14) << padTo("sum of sines", 16)
              << padTo("ratio", 9) << "\n";
    for (std::size_t k = 0; k < r.parameters.size(); ++k) {
      const auto i = static_cast<Eigen::Index>(k);
      char ratio[32];
      std::snprintf(ratio, sizeof ratio, "%.3g", r.predicted_std[i] / r.baseline_std[i]);
      std::cout << padTo(r.parameters[k], 12, false) << padTo(shortNumber(r.model_value[i]), 12)
                << padTo(pct(r.predicted_std[i], r.model_value[i]), 14)
                << padTo(pct(r.baseline_std[i], r.model_value[i]), 16) << padTo(ratio, 9) << "\n";
    }
    std::printf("log det of the relative covariance: %.4g designed, %.4g sum of sines (at %.3g of the torque bounds)\n",
                r.log_det, r.baseline_log_det, r.baseline_scale);
    std::printf("largest velocity: %.3g of its limit\n", r.max_velocity_ratio);
    std::cout << "wrote " << o.out << (o.baseline_out.empty() ? "" : " and " + o.baseline_out) << std::endl;
  }
  return 0;
}

std::function<int()> setupExcite(CLI::App& parent, armopt::app::GlobalOptions& global) {
  auto o = std::make_shared<ExciteCliOptions>();
  CLI::App* sub = parent.add_subcommand(
      "excite",
      "Design the torques of an identification experiment: a Fourier series per joint within torque and "
      "velocity limits that minimises the predicted parameter uncertainty");
  sub->add_option("--model", o->model, "model file (JSON, SI units): the parameters' current values")
      ->required()
      ->type_name("M.json");
  sub->add_option("--duration", o->duration, "length of the experiment (s)")->required()->type_name("T");
  sub->add_option("--rate", o->rate, "sampling rate (Hz): torques are held from each sample to the next")
      ->required()
      ->type_name("HZ");
  sub->add_option("--bounds-u", o->bounds_u,
                  "torque limits (N m): U for +-U on every joint, U1,..,Un, or lo1,hi1,..,lon,hin "
                  "(default +-10 on every joint)")
      ->type_name("..");
  sub->add_option("--bounds-qd", o->bounds_qd, "velocity limits (rad/s), as --bounds-u (default +-2 pi)")
      ->type_name("..");
  sub->add_option("--x0", o->x0,
                  "initial state q..,qd.. of the experiment (default: at rest, hanging: the potential energy's "
                  "minimum nearest q = 0)")
      ->type_name("\"q..,qd..\"");
  sub->add_option("--fit", o->fit, "the parameters to identify, as for armopt identify")
      ->capture_default_str()
      ->type_name("NAMES");
  sub->add_option("--sigma-q", o->sigma_q, "noise level of the angles the experiment will log (rad)")
      ->capture_default_str()
      ->type_name("SIGMA");
  sub->add_option("--sigma-qd", o->sigma_qd, "noise level of logged velocities (rad/s); default: angles only")
      ->type_name("SIGMA");
  sub->add_option("--harmonics", o->harmonics, "harmonics per joint (of 1/duration)")
      ->capture_default_str()
      ->type_name("L");
  sub->add_option("--starts", o->starts, "optimisation starts (the sum-of-sines input and random ones)")
      ->capture_default_str()
      ->type_name("K");
  sub->add_option("--evaluations", o->evaluations, "criterion evaluations per start")
      ->capture_default_str()
      ->type_name("N");
  sub->add_option("--max-seconds", o->max_seconds,
                  "time budget of the whole design (s), shared by the starts still to run; 0: none")
      ->capture_default_str()
      ->type_name("S");
  sub->add_option("--criterion", o->criterion,
                  "d: minimise the log det of the relative covariance; a: its trace (the sum of the relative "
                  "variances, which the worst-determined parameter dominates)")
      ->capture_default_str()
      ->type_name("d|a");
  sub->add_option("--seed", o->seed, "seed of the random starts")->capture_default_str()->type_name("N");
  sub->add_option("--out", o->out, "the designed inputs (CSV: t, u1..un), written whole or not at all")
      ->required()
      ->type_name("U.csv");
  sub->add_option("--baseline-out", o->baseline_out, "also write the plain sum-of-sines input (CSV)")
      ->type_name("B.csv");
  armopt::app::addJsonFlag(*sub, global);
  return [o, sub, &global] { return runExcite(*o, *sub, global); };
}

}  // namespace

ARMOPT_REGISTER_COMMAND("excite", setupExcite);
