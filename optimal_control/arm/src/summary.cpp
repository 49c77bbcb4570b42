#include "armopt/arm_optimal_control/optimize.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "armopt/core/json.hpp"

namespace armopt::arm_optimal_control {

nlohmann::json summaryJson(const ArmProblem& problem, const OptimizeReport& rep) {
  using json = nlohmann::json;
  const oc::Result& r = rep.result;
  json j;
  j["status"] = r.status;
  j["success"] = r.success;
  j["acceptable"] = r.acceptable;   // Solved_To_Acceptable_Level: a solution short of tol
  j["iterate"] = r.iterate;         // "solution", "last iterate" or "none"
  j["cost"] = core::jsonNumber(r.cost);
  j["duration"] = core::jsonNumber(r.duration);
  j["intervals"] = rep.intervals;
  j["iterations"] = rep.iterations;
  j["solve_seconds"] = rep.solve_seconds;
  j["function_seconds"] = rep.function_seconds;
  j["solver_seconds"] = rep.solver_seconds;
  j["max_defect"] = core::jsonNumber(r.max_defect);
  j["local_error"] = core::jsonNumber(rep.local_error);
  j["local_error_relative"] = core::jsonNumber(rep.local_error_relative);
  j["max_scaled_defect"] = core::jsonNumber(rep.max_scaled_defect);
  j["replay_control_overshoot"] = core::jsonNumber(rep.replay_control_overshoot);
  j["effort_along_interpolant"] = core::jsonNumber(rep.effort_along_interpolant);
  j["resimulation_error"] = core::jsonNumber(rep.resimulation_error);
  j["variables"] = r.variables;
  j["constraints"] = r.constraints;
  // Details beyond the fields every summary has (docs/formats.md lists both).
  j["problem"] = problem.source;
  j["method"] = oc::Transcription::methodName(rep.method);
  j["solver"] = r.solver;
  j["solver_detail"] = r.detail;
  j["hessian"] = rep.hessian;
  j["max_violation"] = core::jsonNumber(r.max_violation);
  j["local_error_tolerance"] = rep.tolerance;
  j["local_error_tolerance_source"] = rep.tolerance_given ? "transcription.tolerance" : "default";
  j["tolerance_met"] = rep.tolerance_met;
  j["refinements"] = rep.refinements;
  j["refinement_stop"] = rep.refinement_stop;
  if (rep.refinements > 0) {
    json mesh = json::array();
    for (double f : rep.mesh) mesh.push_back(f);
    j["mesh"] = mesh;  // interval lengths as fractions of T
  }
  j["start"] = {{"index", rep.start}, {"description", rep.start_description}};
  if (!rep.warm_start_note.empty())
    j["warm_start"] = {{"duals", rep.dual_warm_start}, {"note", rep.warm_start_note}};
  j["starts"] = rep.starts;
  j["start_processes"] = rep.start_processes;  // starts solved at once (one process each)
  json h = json::array();
  for (const SolveRecord& s : rep.history)
    h.push_back({{"phase", s.phase}, {"intervals", s.intervals}, {"status", s.status}, {"success", s.success},
                 {"cost", core::jsonNumber(s.cost)}, {"iterations", s.iterations}, {"seconds", s.seconds},
                 {"function_seconds", s.function_seconds}, {"local_error", core::jsonNumber(s.local_error)},
                 {"duals", s.duals}});
  j["history"] = h;
  j["peak_u"] = core::jsonArray(rep.peak_u);
  j["peak_joint_force"] = core::jsonArray(rep.peak_joint_force);
  j["peak_joint_torque"] = core::jsonArray(rep.peak_joint_torque);
  j["replayed_peak_joint_force"] = core::jsonArray(rep.replayed_peak_joint_force);
  j["replayed_peak_joint_torque"] = core::jsonArray(rep.replayed_peak_joint_torque);
  return j;
}
namespace {

std::string format(const char* fmt, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

}  // namespace

std::string optimizeReportText(const ArmProblem& problem, const OptimizeReport& rep) {
  const oc::Result& r = rep.result;
  std::ostringstream out;
  out << "status: " << r.status << (r.success ? (r.acceptable ? " (acceptable, not converged to tol)" : "") : " (not solved)")
      << "\n"
      << "cost: " << format("%.12g", r.cost) << "\n"
      << "effort along the clamped control interpolant: " << format("%.12g", rep.effort_along_interpolant) << "\n"
      << "duration: " << format("%.12g", r.duration) << " s\n"
      << "intervals: " << rep.intervals << " (" << oc::Transcription::methodName(rep.method)
      << (rep.refinements ? ", " + std::to_string(rep.refinements) + " refinements" : std::string()) << ")\n"
      << "iterations: " << rep.iterations << "\n"
      << "local error: " << format("%.3g", rep.local_error) << " (relative " << format("%.3g", rep.local_error_relative)
      << ")\n"
      << "resimulation error: " << format("%.3g", rep.resimulation_error) << "\n"
      << "max defect: " << format("%.3g", r.max_defect) << " (scaled by 1/h, what tol bounds: "
      << format("%.3g", rep.max_scaled_defect) << ")\n"
      << "solve time: " << format("%.3f", rep.solve_seconds) << " s (functions " << format("%.3f", rep.function_seconds)
      << " s, solver " << format("%.3f", rep.solver_seconds) << " s)\n";
  for (int i = 0; i < problem.joints(); ++i) {
    for (const auto& [name, limit, node_peak, replayed] :
         {std::tuple{"|f", problem.joint_force_limit(i), rep.peak_joint_force(i), rep.replayed_peak_joint_force(i)},
          std::tuple{"|r", problem.joint_torque_limit(i), rep.peak_joint_torque(i), rep.replayed_peak_joint_torque(i)}}) {
      if (!std::isfinite(limit)) continue;
      out << "joint load " << name << i + 1 << "|: limit " << format("%.6g", limit) << ", peak at the nodes "
          << format("%.6g", node_peak) << ", along the replayed trajectory " << format("%.6g", replayed) << "\n";
    }
  }
  if (rep.tolerance_given) out << "refinement: " << rep.refinement_stop << "\n";
  if (rep.replay_control_overshoot > 0.0)
    out << "control overshoot before clamping: " << format("%.3g", rep.replay_control_overshoot) << "\n";
  if (!rep.warm_start_note.empty()) out << "warm start: " << rep.warm_start_note << "\n";
  if (rep.starts > 1) out << "best start: " << rep.start << " (" << rep.start_description << ")\n";
  return out.str();
}

std::vector<std::string> optimizeWarnings(const ArmProblem& problem, const OptimizeReport& rep) {
  std::vector<std::string> w;
  if (!rep.result.success) return w;
  if (rep.result.acceptable)
    w.push_back("Ipopt stopped at Solved_To_Acceptable_Level: the point meets the acceptable tolerances, not tol " +
                format("%.3g", problem.solver.tol.value_or(1e-8)) + " (raise max_iter or check the scaling)");
  // The replays clamp the control interpolant to its bounds; a large overshoot means the plan
  // needed torques the motors do not have (a control switch inside an interval).
  const oc::Problem& p = problem.problem;
  double range = 0.0;
  for (int i = 0; i < problem.joints(); ++i)
    if (std::isfinite(p.u_upper(i) - p.u_lower(i))) range = std::max(range, p.u_upper(i) - p.u_lower(i));
  if (range > 0.0 && rep.replay_control_overshoot > 0.01 * range)
    w.push_back("the control interpolant leaves its bounds by up to " + format("%.3g", rep.replay_control_overshoot) +
                " inside an interval (" + format("%.2g", 100.0 * rep.replay_control_overshoot / range) +
                " % of the bound range); the replays clamp it (refine the mesh at the control switches)");
  // The NLP imposes load limits at the nodes only; between them the replayed loads may overshoot.
  for (int i = 0; i < problem.joints(); ++i) {
    for (const auto& [name, limit, replayed] :
         {std::tuple{"|f", problem.joint_force_limit(i), rep.replayed_peak_joint_force(i)},
          std::tuple{"|r", problem.joint_torque_limit(i), rep.replayed_peak_joint_torque(i)}}) {
      if (std::isfinite(limit) && !(replayed <= limit * (1.0 + 1e-6)))
        w.push_back(std::string("joint load ") + name + std::to_string(i + 1) + "| reaches " + format("%.6g", replayed) +
                    " between the nodes (replayed), over its limit " + format("%.6g", limit) + " by " +
                    format("%.2g", 100.0 * (replayed / limit - 1.0)) + " % (add intervals)");
    }
  }
  if (!(rep.local_error <= rep.tolerance))
    w.push_back("local error " + format("%.3g", rep.local_error) + " exceeds " +
                (rep.tolerance_given ? "transcription.tolerance " : "the default tolerance ") +
                format("%.3g", rep.tolerance) +
                (rep.tolerance_given ? " (refinement: " + rep.refinement_stop + ")"
                                     : std::string(" (add intervals or set transcription.tolerance)")));
  return w;
}

}  // namespace armopt::arm_optimal_control
