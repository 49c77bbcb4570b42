#include "armopt/identification/log.hpp"

#include <cmath>
#include <stdexcept>

namespace armopt::identification {
namespace {
constexpr double kMaxLogSpan = 1e5;  // s
}  // namespace

Log logFromTable(const core::Table& table, int joints) {
  Log log{core::JointLog::fromTable(table, joints, core::JointLog::Velocities::Optional), table.source,
          table.lines};
  const std::string& src = log.source;
  // docs/formats.md, Limits: the fit integrates the whole span in substeps of at most 2 ms, so a
  // span beyond 1e5 s (28 hours; a lab's 1 kHz log of an hour is 3.6e3 s) is a unit mistake or
  // garbage: times of 1e300 s crashed Ceres' covariance, steps of 1e10 s would never end.
  const int last = table.rows() - 1;
  if (const double span = log.t[last] - log.t[0]; !(span <= kMaxLogSpan))
    throw std::invalid_argument(src + ":" + std::to_string(log.lineOf(last)) + ": the log spans " +
                                core::formatNumber(span) + " s (t from " + core::formatNumber(log.t[0]) + " to " +
                                core::formatNumber(log.t[last]) +
                                "), more than the 1e5 s an identification integrates; check the time unit");
  return log;
}

Log readLog(const std::string& path, int joints, const core::CsvOptions& options) {
  return logFromTable(core::readCsv(path, options), joints);
}

Log logFromSimulation(const dynamics::SimulationLog& simulation, bool with_velocities) {
  Log log{simulation, "simulation", {}};
  if (!with_velocities) log.qd.resize(simulation.samples(), 0);
  return log;
}

void writeLog(const std::string& path, const Log& log) { core::writeCsv(path, log.toTable(log.source)); }

}  // namespace armopt::identification
