// libFuzzer target: the CSV table reader (core::parseCsv, what readCsv runs on a file's bytes) and
// the log reader on its result (core::JointLog::fromTable for 1 to 3 joints, velocities optional
// and required), on arbitrary bytes.
//
// A refusal is a std::exception (both document std::invalid_argument naming the file and line);
// anything else is a finding, as is an accepted log whose sizes disagree or whose values are not
// finite, or whose times do not increase.
#include "armopt/core/io.hpp"
#include "armopt/core/joint_log.hpp"

#include <cstdint>
#include <cstdlib>
#include <exception>
#include <sstream>
#include <string>

namespace {

void checkLog(const armopt::core::JointLog& log, int joints) {
  const int rows = log.samples();
  if (rows < 2 || log.joints() != joints || log.u.rows() != rows || log.u.cols() != joints) std::abort();
  if (!log.t.allFinite() || !log.q.allFinite() || !log.qd.allFinite() || !log.u.allFinite()) std::abort();
  for (int r = 1; r < rows; ++r)
    if (!(log.t[r] > log.t[r - 1])) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  namespace core = armopt::core;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  core::Table table;
  try {
    table = core::parseCsv(in, "fuzz.csv");
  } catch (const std::exception&) {
    return 0;
  }
  if (table.values.cols() != static_cast<Eigen::Index>(table.names.size()) || !table.values.allFinite()) std::abort();
  for (int joints = 1; joints <= 3; ++joints) {
    for (const auto velocities : {core::JointLog::Velocities::Optional, core::JointLog::Velocities::Required}) {
      try {
        checkLog(core::JointLog::fromTable(table, joints, velocities), joints);
      } catch (const std::exception&) {
      }
    }
  }
  return 0;
}
