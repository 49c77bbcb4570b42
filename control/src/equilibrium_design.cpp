// designEquilibriumLqr and its reports (equilibrium_design.hpp).
#include "armopt/control/equilibrium_design.hpp"
#include "riccati_internal.hpp"

#include "armopt/core/json.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace armopt::control {
namespace {

using internal::shortNumber;

// Bounds of the saturation: both given (checked against each other and u*) or neither (+-inf).
void saturationBounds(const EquilibriumDesignOptions& options, const Eigen::VectorXd& u_star,
                      EquilibriumDesign& design) {
  const Eigen::Index nu = u_star.size();
  const double inf = std::numeric_limits<double>::infinity();
  if (options.u_min.size() == 0 && options.u_max.size() == 0) {
    design.u_min = Eigen::VectorXd::Constant(nu, -inf);
    design.u_max = Eigen::VectorXd::Constant(nu, inf);
    return;
  }
  if (options.u_min.size() != nu || options.u_max.size() != nu)
    throw std::invalid_argument("designEquilibriumLqr: the torque bounds need " + std::to_string(nu) +
                                " entries each (u_min and u_max), not " + std::to_string(options.u_min.size()) +
                                " and " + std::to_string(options.u_max.size()));
  for (Eigen::Index i = 0; i < nu; ++i) {
    const double lo = options.u_min[i], hi = options.u_max[i];
    if (std::isnan(lo) || std::isnan(hi) || !(lo < hi))
      throw std::invalid_argument("designEquilibriumLqr: torque bounds of joint " + std::to_string(i + 1) +
                                  " need lo < hi, got [" + shortNumber(lo) + ", " + shortNumber(hi) + "]");
    if (!(lo < u_star[i] && u_star[i] < hi))
      throw std::invalid_argument("designEquilibriumLqr: the equilibrium torque u" + std::to_string(i + 1) + " = " +
                                  shortNumber(u_star[i]) + " N m is not strictly inside its bounds [" +
                                  shortNumber(lo) + ", " + shortNumber(hi) +
                                  "]: the saturated arm cannot even hold x*; widen the bounds");
  }
  design.u_min = options.u_min;
  design.u_max = options.u_max;
}

std::string matrixText(const std::string& title, const Eigen::MatrixXd& M) {
  std::ostringstream s;
  s << title << " (" << M.rows() << " x " << M.cols() << "):\n";
  char buf[32];
  for (Eigen::Index r = 0; r < M.rows(); ++r) {
    s << " ";
    for (Eigen::Index c = 0; c < M.cols(); ++c) {
      std::snprintf(buf, sizeof buf, " %13.6e", M(r, c));
      s << buf;
    }
    s << "\n";
  }
  return s.str();
}

std::string vectorText(const Eigen::VectorXd& v) {
  std::string s;
  for (Eigen::Index i = 0; i < v.size(); ++i) s += (i ? ", " : "") + shortNumber(v[i], 10);
  return s;
}

}  // namespace

Eigen::VectorXd broadcastDiagonal(const Eigen::Ref<const Eigen::VectorXd>& given, Eigen::Index size, bool positive,
                                  const std::string& what) {
  Eigen::VectorXd d;
  if (given.size() == 0)
    d = Eigen::VectorXd::Ones(size);
  else if (given.size() == 1)
    d = Eigen::VectorXd::Constant(size, given[0]);
  else if (given.size() == size)
    d = given;
  else
    throw std::invalid_argument(what + ": expected " + std::to_string(size) + " diagonal entries (or 1, broadcast), got " +
                                std::to_string(given.size()));
  for (Eigen::Index i = 0; i < size; ++i)
    if (!std::isfinite(d[i]) || (positive ? !(d[i] > 0.0) : !(d[i] >= 0.0)))
      throw std::invalid_argument(what + ": entry " + std::to_string(i + 1) + " is " + shortNumber(d[i]) +
                                  "; every entry must be finite and " + (positive ? "> 0" : ">= 0"));
  return d;
}

EquilibriumDesign designEquilibriumLqr(const dynamics::Model& model, const Eigen::Ref<const Eigen::VectorXd>& x,
                                       const EquilibriumDesignOptions& options) {
  EquilibriumDesign design;
  design.Q = broadcastDiagonal(options.q_diagonal, model.nx(), false, "Q diagonal").asDiagonal();
  design.R = broadcastDiagonal(options.r_diagonal, model.nq(), true, "R diagonal").asDiagonal();
  EquilibriumLqrOptions lqr_options = options.lqr;
  if (options.u_equilibrium) lqr_options.u_equilibrium = options.u_equilibrium;
  if (options.period)
    design.lqr = discreteTimeLinearQuadraticRegulator(model, x, *options.period, design.Q, design.R, lqr_options);
  else
    design.lqr = linearQuadraticRegulator(model, x, design.Q, design.R, lqr_options);
  saturationBounds(options, design.lqr.u_equilibrium, design);
  if (options.region_of_attraction) {
    design.region_of_attraction_options = *options.region_of_attraction;
    design.region_of_attraction =
        estimateRegionOfAttraction(model, design.lqr, design.u_min, design.u_max, design.region_of_attraction_options);
  }
  return design;
}

nlohmann::json equilibriumDesignJson(const EquilibriumDesign& design) {
  const EquilibriumLqr& l = design.lqr;
  nlohmann::json eig = nlohmann::json::array();
  for (Eigen::Index i = 0; i < l.closed_loop_eigenvalues.size(); ++i)
    eig.push_back({core::jsonNumber(l.closed_loop_eigenvalues[i].real()),
                   core::jsonNumber(l.closed_loop_eigenvalues[i].imag())});
  nlohmann::json j = {{"K", core::jsonMatrix(l.K)},
                      {"S", core::jsonMatrix(l.S)},
                      {"u", core::jsonArray(l.u_equilibrium)},
                      {"x", core::jsonArray(l.x_equilibrium)},
                      {"dt", l.discrete() ? nlohmann::json(l.period) : nlohmann::json(nullptr)},
                      {"closed_loop_eigenvalues", eig},
                      {"riccati_residual", core::jsonNumber(l.riccati_residual)}};
  if (design.region_of_attraction) {
    const RegionOfAttractionResult& r = *design.region_of_attraction;
    const RegionOfAttractionOptions& o = design.region_of_attraction_options;
    j["roa"] = {{"radius", r.radius},
                {"samples", o.samples},
                {"fraction", r.fraction},
                {"horizon_s", o.horizon},
                {"seed", o.seed},
                {"failed_radius", core::jsonNumber(r.failed_radius)},
                {"failed_fraction", r.failed_fraction},
                {"reached_max_radius", r.reached_max_radius},
                {"simulations", r.simulations}};
  }
  return j;
}

std::string equilibriumDesignReport(const EquilibriumDesign& design) {
  const EquilibriumLqr& l = design.lqr;
  std::ostringstream s;
  s << (l.discrete() ? "discrete LQR, period " + shortNumber(l.period) + " s (zero-order hold)"
                     : std::string("continuous LQR"))
    << " about x* = (" << vectorText(l.x_equilibrium) << ")\n";
  s << "u* = (" << vectorText(l.u_equilibrium) << ") N m; control u = u* - K (x - x*)\n";
  s << matrixText("K", l.K) << matrixText("S", l.S);
  s << "closed-loop eigenvalues (" << (l.discrete() ? "z-plane" : "s-plane") << "):";
  for (Eigen::Index i = 0; i < l.closed_loop_eigenvalues.size(); ++i) {
    const auto z = l.closed_loop_eigenvalues[i];
    s << (i ? ", " : " ") << shortNumber(z.real());
    if (z.imag() != 0.0) s << (z.imag() < 0 ? " - " : " + ") << shortNumber(std::abs(z.imag())) << "i";
  }
  s << "\nRiccati relative residual " << shortNumber(l.riccati_residual, 3) << "\n";
  if (design.region_of_attraction) {
    const RegionOfAttractionResult& r = *design.region_of_attraction;
    const RegionOfAttractionOptions& o = design.region_of_attraction_options;
    s << "region of attraction (sampled estimate, not a certificate): radius " << shortNumber(r.radius, 4)
      << " rad (max-norm of q - q*, qd = 0), " << shortNumber(100.0 * r.fraction, 4) << " % of " << o.samples
      << " samples converge within " << shortNumber(o.horizon) << " s";
    if (r.reached_max_radius)
      s << "; the largest radius tried converged: the region may be larger";
    else
      s << "; at " << shortNumber(r.failed_radius, 4) << " rad only " << shortNumber(100.0 * r.failed_fraction, 4)
        << " % do";
    s << " (seed " << o.seed << ", " << r.simulations << " simulations)\n";
  }
  return s.str();
}

}  // namespace armopt::control
