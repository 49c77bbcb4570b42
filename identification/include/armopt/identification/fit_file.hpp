// Fit files of `armopt identify` (docs/formats.md, "Fit JSON of identify") and the table it prints.
//
//   {
//     "densities": [{"value": .., "std": ..}, ...],   one per link; std null when not fitted
//     "friction":  [{"value": .., "std": ..}, ...],   one (shared) or one per joint
//     "initial_state": [q.., qd..],                   the estimated state at the log's first sample
//     "parameters": ["density1", ...],               the fitted names, in the order of correlation
//     "correlation": [[..], ...],                     null entries for a parameter not excited
//     "warnings": ["...", ...],
//     "rms_residual": ..,                             rad, unweighted
//     "iterations": .., "converged": .., "solve_seconds": ..
//   }
// plus, for people and scripts that want them: "initial_state_std", "estimates" (the fitted
// parameters by name: value, std, model value, start, excited), "sigma_q", "sigma_qd" (the noise
// levels used, rad and rad/s; null without velocities), "noise_estimated", "rms_residual_qd",
// "residual_variance" (reduced chi-square), "loss", "segments", "model", "log", "samples".
// A standard error that cannot be given (a parameter not excited) is null, as for an unfitted value.
#pragma once

#include "armopt/identification/estimator.hpp"
#include "armopt/identification/log.hpp"

#include <nlohmann/json.hpp>

#include <string>

namespace armopt::identification {

struct FitContext {
  std::string model;  // file names, for the record
  std::string log;
  identification::Loss loss = identification::Loss::Squared;
};

nlohmann::json fitToJson(const identification::FitResult& fit, const identification::Log& log,
                         const FitContext& context = {});
// Writes the fit JSON whole or not at all.
void writeFitFile(const std::string& path, const identification::FitResult& fit, const identification::Log& log,
                  const FitContext& context = {});
// The human-readable report: a table (parameter, estimate, std, relative std, model value), the
// noise levels, residuals, initial state, correlations and warnings.
std::string fitReport(const identification::FitResult& fit, const identification::Log& log,
                      const FitContext& context = {});

}  // namespace armopt::identification
