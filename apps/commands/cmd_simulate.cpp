// `armopt simulate --model M --x0 "q..,qd.." [--inputs U.csv] --duration T --rate HZ [--rtol R]
//  [--noise-q s] [--noise-qd s] [--seed N] --out L.csv [--json]`
//
// A log as an experiment would record it (docs/formats.md): columns t, q1..qn, qd1..qdn, u1..un at
// t = 0, 1/HZ, ..., T (inclusive), adaptive DOPRI5 integration of the true dynamics, u from U.csv
// (columns t, u1..un) held between its rows and past its end (zero-order hold; before its first row
// the first value), or zero without --inputs; iid Gaussian noise on the recorded q and qd.
#include "armopt/app/command.hpp"
#include "armopt/core/io.hpp"
#include "armopt/dynamics/model.hpp"
#include "armopt/dynamics/limits.hpp"
#include "armopt/dynamics/simulate.hpp"

#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>

namespace {

namespace ad = armopt::dynamics;

struct SimulateCliOptions {
  std::string model;
  std::string x0;
  std::string inputs;
  std::string columns;
  double duration = 0.0;
  double rate = 0.0;
  double rtol = 1e-10;
  double noise_q = 0.0;
  double noise_qd = 0.0;
  std::string seed = "0";
  std::string out;
};

// Absolute tolerance per unit of relative tolerance (simulate.hpp: atol = rtol * 1e-2, so rtol
// governs every component above 0.01 rad or rad/s).
constexpr double kAtolPerRtol = 1e-2;

using armopt::core::shortNumber;

std::string vectorText(const Eigen::VectorXd& v) {
  std::ostringstream s;
  s << '[';
  for (Eigen::Index i = 0; i < v.size(); ++i) s << (i ? ", " : "") << shortNumber(v[i], 10);
  s << ']';
  return s.str();
}

// A seed: a whole number in [0, 2^64); CLI11 would wrap "-3" around into a huge unsigned value.
std::uint64_t parseSeed(const std::string& text) {
  std::uint64_t seed = 0;
  const char* end = text.data() + text.size();
  const auto res = std::from_chars(text.data(), end, seed);
  if (text.empty() || res.ec != std::errc() || res.ptr != end)
    throw std::invalid_argument("--seed: expected a whole number from 0 to 18446744073709551615, got '" + text + "'");
  return seed;
}

// A noise level in [0, max] (SimulateOptions::max_sigma_q, max_sigma_qd: docs/formats.md).
void requireNoiseLevel(double value, double max, const std::string& option, const std::string& unit) {
  if (!(value >= 0.0 && value <= max))
    throw std::invalid_argument(option + ": must be a standard deviation from 0 to " + armopt::core::formatNumber(max) +
                                " " + unit + ", got " + armopt::core::formatNumber(value));
}

int runSimulate(const SimulateCliOptions& o, const armopt::app::GlobalOptions& global) {
  // Everything is checked before the integration starts, and nothing is written unless it ends.
  armopt::app::requirePositive(o.duration, "--duration", "seconds");
  armopt::app::requirePositive(o.rate, "--rate", "samples per second (Hz)");
  if (!(o.rtol >= 1e-15 && o.rtol < 1.0))
    throw std::invalid_argument("--rtol: must be in [1e-15, 1) (below 1e-15 it is under rounding error), got " +
                                armopt::core::formatNumber(o.rtol));
  requireNoiseLevel(o.noise_q, ad::SimulateOptions::max_sigma_q, "--noise-q", "rad");
  requireNoiseLevel(o.noise_qd, ad::SimulateOptions::max_sigma_qd, "--noise-qd", "rad/s");
  const std::uint64_t seed = parseSeed(o.seed);
  armopt::app::requireOutputPath(o.out, "--out");
  armopt::app::requireDistinctFiles({{"--model", o.model}, {"--inputs", o.inputs}}, {{"--out", o.out}});

  const ad::Model model = ad::loadModel(o.model);
  const int n = model.nq();
  const Eigen::VectorXd x0 = armopt::core::parseNumberList(o.x0, "--x0");
  if (x0.size() != model.nx())
    throw std::invalid_argument("--x0: expected " + std::to_string(model.nx()) + " numbers (q1..q" +
                                std::to_string(n) + ", qd1..qd" + std::to_string(n) + ") for the " +
                                std::to_string(n) + "-joint model " + o.model + ", got " +
                                std::to_string(x0.size()));
  if (const std::string what = ad::stateMagnitudeProblem(x0, n); !what.empty())
    throw std::invalid_argument("--x0: " + what);

  ad::Input input;
  if (!o.inputs.empty()) input = ad::Input::zeroOrderHold(armopt::core::readCsv(o.inputs, armopt::app::csvOptions(o.columns)), n);

  ad::SimulateOptions options;
  options.integrator = ad::IntegratorKind::Dopri5;
  options.rtol = o.rtol;
  options.atol = o.rtol * kAtolPerRtol;
  options.sigma_q = o.noise_q;
  options.sigma_qd = o.noise_qd;
  options.seed = seed;

  const auto start = std::chrono::steady_clock::now();
  ad::SimulationLog log;
  try {
    log = ad::simulate(model, x0, input, o.duration, o.rate, options);
  } catch (const std::invalid_argument& e) {
    // The library prefixes its own name; the command line names itself already.
    std::string msg = e.what();
    const std::string prefix = "simulate: ";
    if (msg.rfind(prefix, 0) == 0) msg.erase(0, prefix.size());
    throw std::invalid_argument(msg);
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ad::writeSimulationLog(o.out, log);

  const int last = log.samples() - 1;
  const Eigen::VectorXd q_end = log.q.row(last).transpose();
  const Eigen::VectorXd qd_end = log.qd.row(last).transpose();
  if (global.json) {
    Eigen::VectorXd x_end(model.nx());
    x_end << q_end, qd_end;
    armopt::app::printJson({
        {"out", o.out},
        {"samples", log.samples()},
        {"duration", o.duration},
        {"rate", o.rate},
        {"final_time", log.t[last]},
        {"final_state", std::vector<double>(x_end.data(), x_end.data() + x_end.size())},
        {"integrator", "dopri5"},
        {"rtol", options.rtol},
        {"atol", options.atol},
        {"steps", log.stats.steps},
        {"accepted", log.stats.accepted},
        {"rejected", log.stats.rejected},
        {"evaluations", log.stats.evaluations},
        {"noise_q", o.noise_q},
        {"noise_qd", o.noise_qd},
        {"seed", seed},
        {"solve_seconds", seconds},
    });
  } else {
    std::cout << "simulated " << shortNumber(o.duration) << " s of " << model.name << " (" << n << " joints) at "
              << shortNumber(o.rate) << " Hz: " << log.samples() << " samples\n"
              << "integrator: DOPRI5, rtol " << shortNumber(options.rtol) << ", atol " << shortNumber(options.atol)
              << ": " << log.stats.steps << " steps (" << log.stats.accepted << " accepted, " << log.stats.rejected
              << " rejected), " << log.stats.evaluations << " evaluations, " << shortNumber(seconds, 3) << " s\n";
    if (o.noise_q > 0.0 || o.noise_qd > 0.0)
      std::cout << "noise: sigma_q " << shortNumber(o.noise_q) << " rad, sigma_qd " << shortNumber(o.noise_qd)
                << " rad/s, seed " << seed << "\n";
    std::cout << "final state (t = " << shortNumber(log.t[last], 10) << ", as recorded): q = " << vectorText(q_end)
              << ", qd = " << vectorText(qd_end) << "\n"
              << "wrote " << o.out << std::endl;
  }
  return 0;
}

std::function<int()> setupSimulate(CLI::App& parent, armopt::app::GlobalOptions& global) {
  auto o = std::make_shared<SimulateCliOptions>();
  CLI::App* sub = parent.add_subcommand(
      "simulate", "Simulate the arm and record a log (t, q, qd, u) at a fixed rate, as an experiment would");
  sub->add_option("--model", o->model, "model file (JSON, SI units)")->required()->type_name("M.json");
  sub->add_option("--x0", o->x0, "initial state q1..qn,qd1..qdn: comma-separated, rad and rad/s")
      ->required()
      ->type_name("\"q..,qd..\"");
  sub->add_option("--inputs", o->inputs,
                  "torques: CSV with columns t, u1..un (N m), held from each row to the next and past the last "
                  "(zero-order hold; the first row's value before it); zero torque without it")
      ->type_name("U.csv");
  sub->add_option("--duration", o->duration, "simulated time T (s)")->required()->type_name("T");
  sub->add_option("--rate", o->rate, "sampling rate (Hz): samples at t = 0, 1/HZ, ..., T inclusive")
      ->required()
      ->type_name("HZ");
  sub->add_option("--rtol", o->rtol,
                  "relative tolerance of the adaptive DOPRI5 integration (absolute tolerance: rtol/100)")
      ->capture_default_str()
      ->type_name("R");
  sub->add_option("--noise-q", o->noise_q, "standard deviation of iid Gaussian noise on the recorded q (rad)")
      ->capture_default_str()
      ->type_name("SIGMA");
  sub->add_option("--noise-qd", o->noise_qd, "standard deviation of iid Gaussian noise on the recorded qd (rad/s)")
      ->capture_default_str()
      ->type_name("SIGMA");
  sub->add_option("--seed", o->seed, "seed of the noise generator (std::mt19937_64)")
      ->capture_default_str()
      ->type_name("N");
  sub->add_option("--out", o->out, "the log (CSV: t, q1..qn, qd1..qdn, u1..un), written whole or not at all")
      ->required()
      ->type_name("L.csv");
  armopt::app::addColumnsOption(*sub, o->columns);
  armopt::app::addJsonFlag(*sub, global);
  return [o, &global] { return runSimulate(*o, global); };
}

}  // namespace

ARMOPT_REGISTER_COMMAND("simulate", setupSimulate);
