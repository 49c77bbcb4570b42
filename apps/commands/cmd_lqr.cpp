// `armopt lqr --model M --x X [--u U] [--dt H] [--q D] [--r D] [--bounds-u LO:HI,...] [--roa N]
//  [--seed S] [--threads T] [--json]`
//
// LQR about an equilibrium of the arm (control::designEquilibriumLqr): continuous, or discrete at
// the controller period --dt. D is a comma-separated diagonal; one number broadcasts.
#include "armopt/app/command.hpp"
#include "armopt/control/equilibrium_design.hpp"
#include "armopt/core/io.hpp"
#include "armopt/dynamics/model.hpp"

#include <cstdint>
#include <iostream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

namespace {

namespace ac = armopt::control;

struct LqrOptions {
  std::string model;
  std::string x;
  std::string u;
  std::optional<double> dt;
  std::string q;
  std::string r;
  std::string bounds_u;
  int roa = 0;
  std::uint64_t seed = ac::RegionOfAttractionOptions{}.seed;
  int threads = 0;
};

// "LO:HI,..." with one entry per joint, or one entry for all; an entry "U" means -U:U.
void parseTorqueBounds(const std::string& text, int n, Eigen::VectorXd& lo, Eigen::VectorXd& hi) {
  std::vector<std::string> entries;
  std::string::size_type start = 0;
  while (true) {
    const auto comma = text.find(',', start);
    entries.push_back(text.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (entries.size() != 1 && entries.size() != static_cast<std::size_t>(n))
    throw std::invalid_argument("--bounds-u: expected " + std::to_string(n) + " entries LO:HI (or one for every joint), got " +
                                std::to_string(entries.size()));
  lo.resize(n);
  hi.resize(n);
  for (int i = 0; i < n; ++i) {
    const std::string& e = entries[entries.size() == 1 ? 0 : i];
    const std::string what = "--bounds-u entry " + std::to_string(i + 1);
    const auto colon = e.find(':');
    if (colon == std::string::npos) {
      const double u = armopt::core::parseNumberList(e, what)[0];
      if (!(u > 0.0)) throw std::invalid_argument(what + ": a symmetric bound U (meaning -U:U) must be > 0, got " + e);
      lo[i] = -u;
      hi[i] = u;
    } else {
      lo[i] = armopt::core::parseNumberList(e.substr(0, colon), what + " (LO)")[0];
      hi[i] = armopt::core::parseNumberList(e.substr(colon + 1), what + " (HI)")[0];
    }
  }
}

int runLqr(const LqrOptions& o, const armopt::app::GlobalOptions& global) {
  const armopt::dynamics::Model model = armopt::dynamics::loadModel(o.model);
  const Eigen::VectorXd x = armopt::core::parseNumberList(o.x, "--x");
  const int n = model.nq();
  if (x.size() != model.nx())
    throw std::invalid_argument("--x: expected " + std::to_string(model.nx()) + " numbers (q1..q" + std::to_string(n) +
                                ", qd1..qd" + std::to_string(n) + ") for the " + std::to_string(n) +
                                "-joint model " + o.model + ", got " + std::to_string(x.size()));
  ac::EquilibriumDesignOptions d;
  if (!o.u.empty()) d.u_equilibrium = armopt::core::parseNumberList(o.u, "--u");
  if (o.dt) {
    armopt::app::requirePositive(*o.dt, "--dt", "seconds");
    d.period = *o.dt;
  }
  if (!o.q.empty()) d.q_diagonal = armopt::core::parseNumberList(o.q, "--q");
  if (!o.r.empty()) d.r_diagonal = armopt::core::parseNumberList(o.r, "--r");
  if (!o.bounds_u.empty()) parseTorqueBounds(o.bounds_u, n, d.u_min, d.u_max);
  if (o.roa < 0) throw std::invalid_argument("--roa: the number of samples must be positive");
  if (o.roa > 0) {
    ac::RegionOfAttractionOptions roa;
    roa.samples = o.roa;
    roa.seed = o.seed;
    roa.threads = o.threads;
    d.region_of_attraction = roa;
  }
  const ac::EquilibriumDesign design = ac::designEquilibriumLqr(model, x, d);
  if (global.json)
    armopt::app::printJson(ac::equilibriumDesignJson(design));
  else
    std::cout << ac::equilibriumDesignReport(design) << std::flush;
  return 0;
}

std::function<int()> setupLqr(CLI::App& parent, armopt::app::GlobalOptions& global) {
  auto o = std::make_shared<LqrOptions>();
  CLI::App* sub = parent.add_subcommand(
      "lqr", "LQR about an equilibrium of the arm (continuous, or discrete with --dt), with an optional "
             "region-of-attraction estimate under torque saturation");
  sub->add_option("--model", o->model, "model file (JSON, SI units)")->required()->type_name("M.json");
  sub->add_option("--x", o->x, "equilibrium state q1..qn,qd1..qdn (qd = 0): comma-separated, rad and rad/s")
      ->required()
      ->type_name("\"q..,qd..\"");
  sub->add_option("--u", o->u, "equilibrium torques u1..un (N m); default: the holding torque at q")
      ->type_name("\"u..\"");
  sub->add_option_function<double>(
         "--dt", [o](const double& h) { o->dt = h; },
         "discrete design at this controller period (s): zero-order hold, J = sum x'Qx + u'Ru per step")
      ->type_name("H");
  sub->add_option("--q", o->q, "diagonal of Q (2n entries, or 1 for all); default 1 (Q = I)")->type_name("D");
  sub->add_option("--r", o->r, "diagonal of R (n entries, or 1 for all); default 1 (R = I)")->type_name("D");
  sub->add_option("--bounds-u", o->bounds_u,
                  "torque saturation for --roa: LO:HI per joint, comma-separated (one entry for all; U means -U:U)")
      ->type_name("LO:HI,..");
  sub->add_option("--roa", o->roa,
                  "estimate the region of attraction from N sampled initial deviations per radius (0: none)")
      ->type_name("N");
  sub->add_option("--seed", o->seed, "seed of the region-of-attraction samples")->capture_default_str()->type_name("S");
  sub->add_option("--threads", o->threads, "threads for the region-of-attraction runs (0: all cores; the result "
                                           "does not depend on it)")
      ->capture_default_str()
      ->type_name("T");
  armopt::app::addJsonFlag(*sub, global);
  sub->footer(
      "The control is u = u* - K (x - x*). With --json: {\"K\": [[..]], \"S\": [[..]], \"u\": [..], \"x\": [..], "
      "\"dt\": H or null, \"closed_loop_eigenvalues\": [[re, im], ..], \"riccati_residual\": r} and with --roa "
      "\"roa\": {\"radius\", \"samples\", \"fraction\", \"horizon_s\", \"seed\", ...} (docs/formats.md).\n");
  return [o, &global] { return runLqr(*o, global); };
}

}  // namespace

ARMOPT_REGISTER_COMMAND("lqr", setupLqr);
