#include "armopt/optimal_control/replay.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "armopt/core/integrators.hpp"

namespace armopt::optimal_control {
namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();
}  // namespace

namespace {

core::Dopri5Options error_integrator_options(double rtol) {
  if (!(rtol > 0.0) || rtol > 1e-10)
    throw std::invalid_argument("local error: rtol must be in (0, 1e-10], got " + std::to_string(rtol));
  core::Dopri5Options o;
  o.rtol = rtol;
  o.atol = rtol * 1e-2;
  return o;
}

// The scheme's control interpolant clamped to the control bounds: what the motors can apply. The
// quadratic Hermite-Simpson control through u_k, u_mid, u_k+1 overshoots a bound where a control
// switches; a replay integrates the torque the arm can really receive.
void clampedControl(const Transcription& tr, const Eigen::VectorXd& z, int k, double sigma, Eigen::VectorXd& u) {
  tr.control(z, k, sigma, u);
  const Problem& p = tr.problem();
  u = u.cwiseMax(p.u_lower).cwiseMin(p.u_upper);
}

// Integrates interval k from x (in place) under the clamped control interpolant; with a midpoint
// (Hermite-Simpson), x_mid receives the dense output at the interval's middle.
void integrate_interval(const Transcription& tr, const Eigen::VectorXd& z, const Eigen::VectorXd& times, int k,
                        core::Dopri5& integrator, Eigen::VectorXd& x, Eigen::VectorXd& u,
                        Eigen::VectorXd* x_mid = nullptr) {
  const double t0 = times(tr.knotNode(k)), t1 = times(tr.knotNode(k + 1));
  const double h = t1 - t0;
  const auto& f = tr.dynamics();
  auto rhs = [&](double t, const Eigen::VectorXd& xx, Eigen::VectorXd& xdot) {
    clampedControl(tr, z, k, (t - t0) / h, u);
    f.eval(xx, u, xdot);
  };
  if (x_mid == nullptr) {
    integrator.integrate(rhs, t0, t1, x);
    return;
  }
  const double t_mid = times(tr.knotNode(k) + 1);
  integrator.integrate(rhs, t0, t1, x, std::span<const double>(&t_mid, 1),
                       [&](double, const Eigen::VectorXd& xt) { *x_mid = xt; });
}

}  // namespace

LocalError localError(const Transcription& tr, const Eigen::VectorXd& z, double rtol) {
  core::Dopri5 integrator(tr.nx(), error_integrator_options(rtol));
  const Eigen::VectorXd times = tr.nodeTimes(z);
  const bool midpoints = tr.nodesPerInterval() == 2;
  // Betts' scale of each component: 1 + its largest magnitude over the trajectory's nodes.
  Eigen::VectorXd scale = Eigen::VectorXd::Zero(tr.nx());
  for (int j = 0; j < tr.nodes(); ++j) scale = scale.cwiseMax(z.segment(tr.stateIndex(j), tr.nx()).cwiseAbs());
  scale.array() += 1.0;
  LocalError e;
  e.per_interval.resize(tr.intervals());
  Eigen::VectorXd x(tr.nx()), u(tr.nu()), x_mid(tr.nx());
  for (int k = 0; k < tr.intervals(); ++k) {
    x = z.segment(tr.stateIndex(tr.knotNode(k)), tr.nx());
    double err = 0.0, rel = 0.0;
    try {
      integrate_interval(tr, z, times, k, integrator, x, u, midpoints ? &x_mid : nullptr);
      const Eigen::VectorXd d_end = x - z.segment(tr.stateIndex(tr.knotNode(k + 1)), tr.nx());
      err = d_end.cwiseAbs().maxCoeff();
      rel = d_end.cwiseAbs().cwiseQuotient(scale).maxCoeff();
      if (midpoints) {
        const Eigen::VectorXd d_mid = x_mid - z.segment(tr.stateIndex(tr.knotNode(k) + 1), tr.nx());
        err = std::max(err, d_mid.cwiseAbs().maxCoeff());
        rel = std::max(rel, d_mid.cwiseAbs().cwiseQuotient(scale).maxCoeff());
      }
      if (!std::isfinite(err) || !std::isfinite(rel)) err = rel = kInf;
    } catch (const core::IntegrationError&) {
      err = rel = kInf;
    }
    e.per_interval(k) = err;
    e.max = std::max(e.max, err);
    e.max_relative = std::max(e.max_relative, rel);
  }
  return e;
}

double resimulationError(const Transcription& tr, const Eigen::VectorXd& z, double rtol) {
  core::Dopri5 integrator(tr.nx(), error_integrator_options(rtol));
  const Eigen::VectorXd times = tr.nodeTimes(z);
  Eigen::VectorXd x = z.segment(tr.stateIndex(0), tr.nx()), u(tr.nu());
  try {
    for (int k = 0; k < tr.intervals(); ++k) integrate_interval(tr, z, times, k, integrator, x, u);
  } catch (const core::IntegrationError&) {
    return kInf;
  }
  const double err = (x - z.segment(tr.stateIndex(tr.nodes() - 1), tr.nx())).cwiseAbs().maxCoeff();
  return std::isfinite(err) ? err : kInf;
}

double controlOvershoot(const Transcription& tr, const Eigen::VectorXd& z) {
  const Problem& p = tr.problem();
  Eigen::VectorXd u0(tr.nu()), um(tr.nu()), u1(tr.nu());
  double worst = 0.0;
  for (int k = 0; k < tr.intervals(); ++k) {
    tr.control(z, k, 0.0, u0);
    tr.control(z, k, 0.5, um);
    tr.control(z, k, 1.0, u1);
    for (int i = 0; i < tr.nu(); ++i) {
      // u(s) = a + b s + c s^2 through the three samples (exact for linear and quadratic
      // interpolants); its extremes on [0, 1] are at the ends or at the vertex -b / 2c.
      const double a = u0(i), b = -3.0 * u0(i) + 4.0 * um(i) - u1(i), c = 2.0 * u0(i) - 4.0 * um(i) + 2.0 * u1(i);
      double lo = std::min(u0(i), u1(i)), hi = std::max(u0(i), u1(i));
      if (c != 0.0) {
        const double s = -b / (2.0 * c);
        if (s > 0.0 && s < 1.0) {
          const double v = a + b * s + c * s * s;
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
      }
      worst = std::max({worst, p.u_lower(i) - lo, hi - p.u_upper(i)});
    }
  }
  return worst;
}

double clampedEffort(const Transcription& tr, const Eigen::VectorXd& z) {
  // Gauss-Legendre, 4 points on [0, 1] (Abramowitz & Stegun 25.4.30, mapped from [-1, 1]).
  static const double a = std::sqrt(3.0 / 7.0 - 2.0 / 7.0 * std::sqrt(6.0 / 5.0));
  static const double b = std::sqrt(3.0 / 7.0 + 2.0 / 7.0 * std::sqrt(6.0 / 5.0));
  static const double wa = (18.0 + std::sqrt(30.0)) / 36.0, wb = (18.0 - std::sqrt(30.0)) / 36.0;
  const double nodes[4] = {0.5 * (1 - b), 0.5 * (1 - a), 0.5 * (1 + a), 0.5 * (1 + b)};
  const double weights[4] = {0.5 * wb, 0.5 * wa, 0.5 * wa, 0.5 * wb};
  constexpr int kPieces = 8;
  const Eigen::VectorXd times = tr.nodeTimes(z);
  Eigen::VectorXd u(tr.nu());
  double effort = 0.0;
  for (int k = 0; k < tr.intervals(); ++k) {
    const double h = times(tr.knotNode(k + 1)) - times(tr.knotNode(k));
    for (int piece = 0; piece < kPieces; ++piece)
      for (int q = 0; q < 4; ++q) {
        clampedControl(tr, z, k, (piece + nodes[q]) / kPieces, u);
        effort += weights[q] * (h / kPieces) * u.squaredNorm();
      }
  }
  return effort;
}

bool sampleInterval(const Transcription& tr, const Eigen::VectorXd& z, int k, int samples,
                    const std::function<void(double, const Eigen::VectorXd&, const Eigen::VectorXd&)>& observer,
                    double rtol) {
  if (samples < 1) throw std::invalid_argument("sampleInterval: samples must be >= 1");
  if (k < 0 || k >= tr.intervals()) throw std::invalid_argument("sampleInterval: no interval " + std::to_string(k));
  core::Dopri5 integrator(tr.nx(), error_integrator_options(rtol));
  const Eigen::VectorXd times = tr.nodeTimes(z);
  const double t0 = times(tr.knotNode(k)), t1 = times(tr.knotNode(k + 1)), h = t1 - t0;
  std::vector<double> outputs(static_cast<std::size_t>(samples) + 1);
  for (int s = 0; s <= samples; ++s) outputs[static_cast<std::size_t>(s)] = s == samples ? t1 : t0 + h * s / samples;
  Eigen::VectorXd x = z.segment(tr.stateIndex(tr.knotNode(k)), tr.nx()), u(tr.nu()), us(tr.nu());
  const auto& f = tr.dynamics();
  auto rhs = [&](double t, const Eigen::VectorXd& xx, Eigen::VectorXd& xdot) {
    clampedControl(tr, z, k, (t - t0) / h, u);
    f.eval(xx, u, xdot);
  };
  auto observe = [&](double t, const Eigen::VectorXd& xt) {
    clampedControl(tr, z, k, (t - t0) / h, us);  // its own buffer: rhs's u may be mid-step
    observer(t, xt, us);
  };
  try {
    integrator.integrate(rhs, t0, t1, x, std::span<const double>(outputs), observe);
  } catch (const core::IntegrationError&) {
    return false;
  }
  return true;
}

}  // namespace armopt::optimal_control
