// Region of attraction by sampling and bisection, simulated in parallel with per-sample seeds.
#include "armopt/control/region_of_attraction.hpp"
#include "armopt/control/parallel.hpp"
#include "riccati_internal.hpp"

#include "armopt/dynamics/aba.hpp"
#include "armopt/dynamics/data.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>

namespace armopt::control {
namespace {

// A uniform double in [0, 1) from the top 53 bits: the same on every platform, unlike
// std::uniform_real_distribution, whose algorithm the standard leaves open.
double unitUniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

void checkInputs(const dynamics::Model& model, const EquilibriumLqr& c, const Eigen::Ref<const Eigen::VectorXd>& u_min,
                 const Eigen::Ref<const Eigen::VectorXd>& u_max, const RegionOfAttractionOptions& o) {
  const std::string who = "estimateRegionOfAttraction";
  const int nq = model.nq();
  if (c.x_equilibrium.size() != model.nx() || c.u_equilibrium.size() != nq || c.K.rows() != nq ||
      c.K.cols() != model.nx())
    throw std::invalid_argument(who + ": the controller was not designed for this model (sizes differ)");
  if (u_min.size() != nq || u_max.size() != nq)
    throw std::invalid_argument(who + ": u_min and u_max need one entry per joint (" + std::to_string(nq) + ")");
  for (int i = 0; i < nq; ++i) {
    const double u = c.u_equilibrium[i];
    if (!(u_min[i] < u && u < u_max[i]))
      throw std::invalid_argument(who + ": the equilibrium torque u*" + std::to_string(i + 1) + " = " +
                                  internal::shortNumber(u, 10) + " is not strictly inside [u_min, u_max] = [" +
                                  internal::shortNumber(u_min[i], 10) + ", " + internal::shortNumber(u_max[i], 10) +
                                  "]: the saturated controller cannot hold the equilibrium");
  }
  if (o.samples < 1) throw std::invalid_argument(who + ": samples must be at least 1");
  if (!(o.success_fraction > 0.0 && o.success_fraction <= 1.0))
    throw std::invalid_argument(who + ": success_fraction must lie in (0, 1]");
  if (!(o.horizon > 0.0) || !std::isfinite(o.horizon)) throw std::invalid_argument(who + ": horizon must be positive");
  if (!(o.convergence_tolerance > 0.0)) throw std::invalid_argument(who + ": convergence_tolerance must be positive");
  if (!(o.max_radius > 0.0) || !std::isfinite(o.max_radius))
    throw std::invalid_argument(who + ": max_radius must be positive and finite");
  if (!(o.radius_tolerance > 0.0)) throw std::invalid_argument(who + ": radius_tolerance must be positive");
  if (o.threads < 0) throw std::invalid_argument(who + ": threads must be >= 0 (0: one per core)");
  o.integrator.validate();
}

// One worker's simulator: its own dynamics workspace and integrator, so threads share nothing
// but the immutable model and controller.
class ClosedLoop {
 public:
  ClosedLoop(const dynamics::Model& model, const EquilibriumLqr& c, const Eigen::VectorXd& u_min,
             const Eigen::VectorXd& u_max, const core::Dopri5Options& integrator)
      : model_(model),
        c_(c),
        u_min_(u_min),
        u_max_(u_max),
        data_(model),
        dopri_(model.nx(), integrator),
        nq_(model.nq()),
        u_(nq_),
        dx_(model.nx()) {}

  // ||x(horizon) - x*||_inf from x* + (r d, 0); infinity when the integration fails.
  double finalDeviation(const Eigen::VectorXd& dq, double horizon) {
    Eigen::VectorXd x = c_.x_equilibrium;
    x.head(nq_) += dq;
    try {
      if (c_.discrete()) {
        // Sample, hold, integrate to the next sample: the controller the discrete design assumed.
        const long segments = std::max(1L, static_cast<long>(std::ceil(horizon / c_.period - 1e-9)));
        for (long k = 0; k < segments; ++k) {
          const double t0 = static_cast<double>(k) * c_.period;
          const double t1 = std::min(horizon, static_cast<double>(k + 1) * c_.period);
          control(x);
          auto held = [this](double, const Eigen::VectorXd& xs, Eigen::VectorXd& xdot) { plant(xs, xdot); };
          dopri_.integrate(held, t0, t1, x);
          if (!x.allFinite()) return std::numeric_limits<double>::infinity();
        }
      } else {
        auto feedback = [this](double, const Eigen::VectorXd& xs, Eigen::VectorXd& xdot) {
          control(xs);
          plant(xs, xdot);
        };
        dopri_.integrate(feedback, 0.0, horizon, x);
      }
    } catch (const core::IntegrationError&) {
      return std::numeric_limits<double>::infinity();
    }
    const double d = (x - c_.x_equilibrium).cwiseAbs().maxCoeff();
    return std::isfinite(d) ? d : std::numeric_limits<double>::infinity();
  }

  long evaluations() const { return dopri_.stats().evaluations; }

 private:
  // u_ = clamp(u* - K (x - x*)).
  void control(const Eigen::VectorXd& x) {
    dx_ = x - c_.x_equilibrium;
    u_ = c_.u_equilibrium;
    u_.noalias() -= c_.K * dx_;
    u_ = u_.cwiseMax(u_min_).cwiseMin(u_max_);
  }
  void plant(const Eigen::VectorXd& x, Eigen::VectorXd& xdot) {
    xdot.head(nq_) = x.tail(nq_);
    xdot.tail(nq_) = dynamics::aba(model_, data_, x.head(nq_), x.tail(nq_), u_);
  }

  const dynamics::Model& model_;
  const EquilibriumLqr& c_;
  const Eigen::VectorXd u_min_, u_max_;
  dynamics::Data data_;
  core::Dopri5 dopri_;
  int nq_;
  Eigen::VectorXd u_, dx_;
};

struct Deviations {
  std::vector<double> values;
  long evaluations = 0;
};

Deviations simulateAll(const dynamics::Model& model, const EquilibriumLqr& c, const Eigen::VectorXd& u_min,
                       const Eigen::VectorXd& u_max, double radius, const RegionOfAttractionOptions& o) {
  const int n = o.samples;
  const int threads = workerCount(o.threads, n, "estimateRegionOfAttraction");
  Deviations out;
  out.values.assign(static_cast<std::size_t>(n), 0.0);
  // One simulator per worker, made by its first sample; each sample writes only its slot.
  std::vector<std::optional<ClosedLoop>> loops(static_cast<std::size_t>(threads));
  forEachTask(n, threads, [&](int j, int worker) {
    std::optional<ClosedLoop>& loop = loops[static_cast<std::size_t>(worker)];
    if (!loop) loop.emplace(model, c, u_min, u_max, o.integrator);
    const Eigen::VectorXd dq = radius * sampleDirection(o.seed, static_cast<std::uint64_t>(j), model.nq());
    out.values[static_cast<std::size_t>(j)] = loop->finalDeviation(dq, o.horizon);
  });
  long evaluations = 0;
  for (const std::optional<ClosedLoop>& loop : loops)
    if (loop) evaluations += loop->evaluations();
  out.evaluations = evaluations;
  return out;
}

}  // namespace

Eigen::VectorXd sampleDirection(std::uint64_t seed, std::uint64_t index, int nq) {
  if (nq < 1) throw std::invalid_argument("sampleDirection: nq must be at least 1");
  std::seed_seq sequence{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                         static_cast<std::uint32_t>(index), static_cast<std::uint32_t>(index >> 32)};
  std::mt19937_64 rng(sequence);
  // The cube's 2 nq faces have equal area, so a uniform face then a uniform point on it is uniform
  // on the surface.
  const int face = std::min(2 * nq - 1, static_cast<int>(unitUniform(rng) * 2 * nq));
  Eigen::VectorXd d(nq);
  for (int i = 0; i < nq; ++i) d[i] = 2.0 * unitUniform(rng) - 1.0;
  d[face / 2] = face % 2 == 0 ? 1.0 : -1.0;
  return d;
}

std::vector<double> finalDeviations(const dynamics::Model& model, const EquilibriumLqr& controller,
                                    const Eigen::Ref<const Eigen::VectorXd>& u_min,
                                    const Eigen::Ref<const Eigen::VectorXd>& u_max, double radius,
                                    const RegionOfAttractionOptions& options) {
  checkInputs(model, controller, u_min, u_max, options);
  if (!(radius >= 0.0) || !std::isfinite(radius))
    throw std::invalid_argument("finalDeviations: the radius must be finite and >= 0");
  return simulateAll(model, controller, u_min, u_max, radius, options).values;
}

RegionOfAttractionResult estimateRegionOfAttraction(const dynamics::Model& model, const EquilibriumLqr& controller,
                                                    const Eigen::Ref<const Eigen::VectorXd>& u_min,
                                                    const Eigen::Ref<const Eigen::VectorXd>& u_max,
                                                    const RegionOfAttractionOptions& options) {
  checkInputs(model, controller, u_min, u_max, options);
  const Eigen::VectorXd lo_u = u_min, hi_u = u_max;
  RegionOfAttractionResult result;
  auto trial = [&](double r) {
    const Deviations d = simulateAll(model, controller, lo_u, hi_u, r, options);
    RadiusTrial t;
    t.radius = r;
    t.converged = static_cast<int>(
        std::count_if(d.values.begin(), d.values.end(), [&](double v) { return v < options.convergence_tolerance; }));
    t.fraction = static_cast<double>(t.converged) / options.samples;
    result.trials.push_back(t);
    result.simulations += options.samples;
    result.evaluations += d.evaluations;
    return t;
  };
  // r = 0 is x* itself and converges trivially: the bracket's lower end needs no simulation.
  double lo = 0.0, lo_fraction = 1.0;
  const RadiusTrial top = trial(options.max_radius);
  if (top.fraction >= options.success_fraction) {
    result.radius = top.radius;
    result.fraction = top.fraction;
    result.failed_radius = std::numeric_limits<double>::infinity();
    result.failed_fraction = 0.0;
    result.reached_max_radius = true;
    return result;
  }
  double hi = top.radius, hi_fraction = top.fraction;
  while (hi - lo > options.radius_tolerance) {
    const RadiusTrial mid = trial(0.5 * (lo + hi));
    if (mid.fraction >= options.success_fraction) {
      lo = mid.radius;
      lo_fraction = mid.fraction;
    } else {
      hi = mid.radius;
      hi_fraction = mid.fraction;
    }
  }
  result.radius = lo;
  result.fraction = lo_fraction;
  result.failed_radius = hi;
  result.failed_fraction = hi_fraction;
  return result;
}

}  // namespace armopt::control
