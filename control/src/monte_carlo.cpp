// The Monte Carlo batch of monte_carlo.hpp: plants on worker threads, quantiles, the worst plant.
#include "armopt/control/monte_carlo.hpp"
#include "armopt/control/parallel.hpp"

#include "armopt/core/integrators.hpp"
#include "armopt/core/json.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace armopt::control {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Plant i on its own: parameters, then the noise seed, from seed + i.
MonteCarloPlant runPlant(const PlantDistribution& distribution, const TrackingReference& reference,
                         Controller& controller, const MonteCarloOptions& options, int i) {
  std::mt19937_64 rng(options.seed + static_cast<std::uint64_t>(i));
  MonteCarloPlant out;
  out.parameters = distribution.draw(rng);
  out.noise_seed = rng();
  ClosedLoopOptions o = options.closed_loop;
  o.seed = out.noise_seed;
  try {
    const ClosedLoopResult r = simulateClosedLoop(distribution.plant(out.parameters), reference, controller, o);
    out.trajectory_end_error = r.trajectory_end_error;
    out.final_error = r.final_error;
    out.final_error_qd = r.final_error_qd;
    out.max_tracking_error = r.max_tracking_error;
    out.saturated_fraction = r.saturated_fraction;
    out.success = r.success;
  } catch (const core::IntegrationError& e) {
    out.failure = e.what();
    out.trajectory_end_error = out.final_error = out.final_error_qd = out.max_tracking_error = kInf;
    out.success = false;
  }
  return out;
}

}  // namespace

double quantile(std::vector<double> values, double p) {
  if (values.empty()) throw std::invalid_argument("quantile: no values");
  if (!(p >= 0.0 && p <= 1.0)) throw std::invalid_argument("quantile: p must lie in [0, 1]");
  std::sort(values.begin(), values.end());
  const double position = p * static_cast<double>(values.size() - 1);
  const auto lo = static_cast<std::size_t>(std::floor(position));
  const std::size_t hi = std::min(lo + 1, values.size() - 1);
  const double w = position - static_cast<double>(lo);
  if (w == 0.0 || values[lo] == values[hi]) return values[lo];
  return values[lo] + w * (values[hi] - values[lo]);  // +inf when values[hi] is
}

MonteCarloResult runMonteCarlo(const PlantDistribution& distribution, const TrackingReference& reference,
                               const Controller& controller, const MonteCarloOptions& options) {
  if (options.plants < 1) throw std::invalid_argument("runMonteCarlo: plants must be >= 1");
  const auto start = std::chrono::steady_clock::now();
  const int n = options.plants;
  const int requested = workerCount(options.threads, n, "runMonteCarlo");  // refuses threads < 0
  // A controller that is not thread-safe runs its plants serially (MPC: Ipopt with sequential MUMPS).
  const int threads = controller.threadSafe() ? requested : 1;

  MonteCarloResult result;
  result.plants.resize(static_cast<std::size_t>(n));
  std::vector<std::unique_ptr<Controller>> clones(static_cast<std::size_t>(threads));
  forEachTask(n, threads, [&](int i, int worker) {
    std::unique_ptr<Controller>& c = clones[static_cast<std::size_t>(worker)];
    if (!c) c = controller.clone();
    result.plants[static_cast<std::size_t>(i)] = runPlant(distribution, reference, *c, options, i);
  });

  std::vector<double> errors;
  errors.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const MonteCarloPlant& p = result.plants[static_cast<std::size_t>(i)];
    errors.push_back(p.final_error);
    if (p.success) ++result.successes;
    if (result.worst < 0 || p.final_error > result.plants[static_cast<std::size_t>(result.worst)].final_error)
      result.worst = i;
  }
  result.names = distribution.names();
  result.mean = distribution.mean();
  result.notes = distribution.notes();
  if (!controller.threadSafe() && options.threads != 1)
    result.notes.push_back("the " + controller.name() +
                           " controller is not thread-safe (Ipopt with Debian's sequential MUMPS): the plants ran "
                           "serially, on 1 thread");
  result.success_rate = static_cast<double>(result.successes) / n;
  result.success_tolerance = options.closed_loop.success_tolerance;
  result.final_error_quantiles = {quantile(errors, 0.5), quantile(errors, 0.95), quantile(errors, 1.0)};
  result.seed = options.seed;
  result.threads = threads;
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

nlohmann::json monteCarloJson(const MonteCarloResult& r) {
  const auto named = [&r](const Eigen::VectorXd& v) {
    nlohmann::json j = nlohmann::json::object();
    for (std::size_t k = 0; k < r.names.size(); ++k) j[r.names[k]] = core::jsonNumber(v(static_cast<Eigen::Index>(k)));
    return j;
  };
  nlohmann::json j;
  j["plants"] = r.plants.size();
  j["seed"] = r.seed;
  j["success_rate"] = r.success_rate;
  j["successes"] = r.successes;
  j["success_tolerance"] = r.success_tolerance;
  j["final_error_quantiles"] = {{"p50", core::jsonNumber(r.final_error_quantiles.p50)},
                                {"p95", core::jsonNumber(r.final_error_quantiles.p95)},
                                {"max", core::jsonNumber(r.final_error_quantiles.max)}};
  if (r.worst >= 0) {
    const MonteCarloPlant& w = r.plants[static_cast<std::size_t>(r.worst)];
    j["worst_plant"] = {{"index", r.worst},
                        {"seed", r.seed + static_cast<std::uint64_t>(r.worst)},
                        {"final_error", core::jsonNumber(w.final_error)},
                        {"max_tracking_error", core::jsonNumber(w.max_tracking_error)},
                        {"parameters", named(w.parameters)},
                        {"failure", w.failure.empty() ? nlohmann::json(nullptr) : nlohmann::json(w.failure)}};
  }
  j["parameter_mean"] = named(r.mean);
  j["notes"] = r.notes;
  j["threads"] = r.threads;
  j["seconds"] = r.seconds;
  return j;
}

}  // namespace armopt::control
