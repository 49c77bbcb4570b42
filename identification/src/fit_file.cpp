#include "armopt/identification/fit_file.hpp"
#include "armopt/core/json.hpp"

#include "armopt/core/io.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

namespace armopt::identification {
namespace {


nlohmann::json entries(const Eigen::VectorXd& value, const Eigen::VectorXd& std) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < value.size(); ++i) a.push_back({{"value", value[i]}, {"std", core::jsonNumber(std[i])}});
  return a;
}


std::string g(double v, int digits = 6) {
  if (!std::isfinite(v)) return "-";
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

std::string pad(const std::string& s, std::size_t width, bool right = false) {
  if (s.size() >= width) return s;
  return right ? std::string(width - s.size(), ' ') + s : s + std::string(width - s.size(), ' ');
}

}  // namespace

nlohmann::json fitToJson(const identification::FitResult& fit, const identification::Log& log,
                         const FitContext& context) {
  nlohmann::json j;
  j["densities"] = entries(fit.densities, fit.density_std);
  j["friction"] = entries(fit.friction, fit.friction_std);
  j["initial_state"] = core::jsonArray(fit.initial_state);
  j["initial_state_std"] = core::jsonArray(fit.initial_state_std);
  j["parameters"] = fit.parameters;
  nlohmann::json corr = nlohmann::json::array();
  for (Eigen::Index r = 0; r < fit.correlation.rows(); ++r) corr.push_back(core::jsonArray(fit.correlation.row(r).transpose()));
  j["correlation"] = corr;
  j["warnings"] = fit.warnings;
  j["rms_residual"] = fit.rms_residual;
  j["iterations"] = fit.iterations;
  j["converged"] = fit.converged;
  j["solve_seconds"] = fit.solve_seconds;
  // Extensions.
  nlohmann::json est = nlohmann::json::object();
  for (std::size_t k = 0; k < fit.parameters.size(); ++k) {
    const auto i = static_cast<Eigen::Index>(k);
    est[fit.parameters[k]] = {{"value", fit.estimate[i]},
                              {"std", core::jsonNumber(fit.std[i])},
                              {"model", fit.model_value[i]},
                              {"start", fit.start[i]},
                              {"excited", static_cast<bool>(fit.excited[k])}};
  }
  j["estimates"] = est;
  j["sigma_q"] = fit.sigma_q;
  j["sigma_qd"] = log.hasVelocities() ? nlohmann::json(fit.sigma_qd) : nlohmann::json(nullptr);
  j["noise_estimated"] = {{"q", fit.sigma_q_estimated}, {"qd", fit.sigma_qd_estimated}};
  j["rms_residual_qd"] = log.hasVelocities() ? nlohmann::json(fit.rms_residual_qd) : nlohmann::json(nullptr);
  j["residual_variance"] = fit.residual_variance;
  j["loss"] = context.loss == identification::Loss::Huber ? "huber" : "squared";
  j["segments"] = fit.segments;
  j["iterations_multiple_shooting"] = fit.iterations_multiple_shooting;
  j["iterations_single_shooting"] = fit.iterations_single_shooting;
  j["termination"] = fit.termination;
  if (!context.model.empty()) j["model"] = context.model;
  if (!context.log.empty()) j["log"] = context.log;
  j["samples"] = log.samples();
  return j;
}

void writeFitFile(const std::string& path, const identification::FitResult& fit, const identification::Log& log,
                  const FitContext& context) {
  core::writeFileAtomically(path, fitToJson(fit, log, context).dump(2) + "\n");
}

std::string fitReport(const identification::FitResult& fit, const identification::Log& log,
                      const FitContext& context) {
  std::ostringstream s;
  const int n = log.joints();
  s << "identified " << fit.parameters.size() << " parameter" << (fit.parameters.size() == 1 ? "" : "s") << " of "
    << fit.model.name << " from " << (context.log.empty() ? log.source : context.log) << " (" << log.samples()
    << " samples over " << g(log.duration()) << " s, " << (log.hasVelocities() ? "angles and velocities" : "angles only")
    << (context.loss == identification::Loss::Huber ? ", Huber loss" : "") << ")\n";
  s << "  " << fit.iterations << " iterations (" << fit.iterations_multiple_shooting << " multiple shooting over "
    << fit.segments << " segments, " << fit.iterations_single_shooting << " single shooting), "
    << (fit.converged ? "converged" : "NOT converged") << ", " << g(fit.solve_seconds, 3) << " s\n\n";
  s << pad("parameter", 12) << pad("estimate", 18, true) << pad("std", 14, true) << pad("std/value", 12, true)
    << pad("model", 14, true) << pad("start", 14, true) << "\n";
  for (std::size_t k = 0; k < fit.parameters.size(); ++k) {
    const auto i = static_cast<Eigen::Index>(k);
    const double rel = fit.std[i] / std::abs(fit.estimate[i]);
    s << pad(fit.parameters[k], 12) << pad(g(fit.estimate[i], 10), 18, true) << pad(g(fit.std[i], 4), 14, true)
      << pad(std::isfinite(rel) ? g(100.0 * rel, 3) + " %" : "-", 12, true) << pad(g(fit.model_value[i]), 14, true)
      << pad(g(fit.start[i]), 14, true) << (fit.excited[k] ? "" : "   (not excited: held)") << "\n";
  }
  s << "\nnoise: sigma_q " << g(fit.sigma_q, 4) << " rad" << (fit.sigma_q_estimated ? " (estimated)" : " (given)");
  if (log.hasVelocities())
    s << ", sigma_qd " << g(fit.sigma_qd, 4) << " rad/s" << (fit.sigma_qd_estimated ? " (estimated)" : " (given)");
  s << "\nrms residual: " << g(fit.rms_residual, 4) << " rad";
  if (log.hasVelocities()) s << ", " << g(fit.rms_residual_qd, 4) << " rad/s";
  s << " (reduced chi-square " << g(fit.residual_variance, 4) << ")\n";
  s << "initial state (t = " << g(log.t[0]) << "):";
  for (int i = 0; i < 2 * n; ++i)
    s << " " << (i < n ? "q" : "qd") << (i % n + 1) << " = " << g(fit.initial_state[i], 8) << " +- "
      << g(fit.initial_state_std[i], 3);
  s << "\n";
  if (fit.parameters.size() > 1) {
    s << "correlation:\n";
    for (Eigen::Index r = 0; r < fit.correlation.rows(); ++r) {
      s << "  " << pad(fit.parameters[static_cast<std::size_t>(r)], 12);
      for (Eigen::Index c = 0; c < fit.correlation.cols(); ++c) {
        char buf[16];
        if (std::isfinite(fit.correlation(r, c)))
          std::snprintf(buf, sizeof buf, "%8.4f", fit.correlation(r, c));
        else
          std::snprintf(buf, sizeof buf, "%8s", "-");
        s << buf;
      }
      s << "\n";
    }
  }
  for (const auto& w : fit.warnings) s << "warning: " << w << "\n";
  return s.str();
}

}  // namespace armopt::identification
