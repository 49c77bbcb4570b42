// core::JointLog, the (t, q, qd, u) part of every log and trajectory table: its column names and
// order, an exact round trip through CSV, and what fromTable refuses (docs/formats.md, "Tables").
#include "armopt/core/joint_log.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using armopt::core::JointLog;
using armopt::core::Table;
using Velocities = JointLog::Velocities;

// Two joints, three samples; qd only when asked. Values distinct per cell, so that a column put in
// the wrong place shows.
JointLog sample(bool velocities) {
  JointLog log;
  log.t = Eigen::Vector3d(0.0, 0.1, 0.25);
  log.q.resize(3, 2);
  log.q << 0.1, -0.2, 0.3, -0.4, 1.0 / 3.0, 0.6;
  log.u = 10.0 * log.q.array() + 1.0;
  log.qd = velocities ? Eigen::MatrixXd(-3.0 * log.q.array() + 0.5) : Eigen::MatrixXd(3, 0);
  return log;
}

Table parse(const std::string& text) {
  std::istringstream in(text);
  return armopt::core::parseCsv(in, "L.csv");
}

void expectRefused(const Table& table, Velocities velocities, const std::vector<std::string>& words) {
  try {
    JointLog::fromTable(table, 2, velocities, "trajectory");
    ADD_FAILURE() << "accepted; expected a refusal with " << words.front();
  } catch (const std::invalid_argument& e) {
    for (const std::string& w : words) EXPECT_NE(std::string(e.what()).find(w), std::string::npos) << e.what();
  }
}

TEST(JointLog, ColumnsInOrderWithAndWithoutVelocities) {
  const JointLog full = sample(true);
  EXPECT_EQ(full.columnNames(), (std::vector<std::string>{"t", "q1", "q2", "qd1", "qd2", "u1", "u2"}));
  const Eigen::MatrixXd m = full.matrix();
  ASSERT_EQ(m.cols(), 7);
  EXPECT_EQ(m.col(0), full.t);
  EXPECT_EQ(m.middleCols(1, 2), full.q);
  EXPECT_EQ(m.middleCols(3, 2), full.qd);
  EXPECT_EQ(m.rightCols(2), full.u);
  const JointLog angles = sample(false);
  EXPECT_FALSE(angles.hasVelocities());
  EXPECT_EQ(angles.columnNames(), (std::vector<std::string>{"t", "q1", "q2", "u1", "u2"}));
  EXPECT_EQ(angles.matrix().rightCols(2), angles.u);

  JointLog ragged = full;
  ragged.u.conservativeResize(2, 2);
  EXPECT_THROW(ragged.matrix(), std::invalid_argument);
}

TEST(JointLog, RoundTripThroughCsvIsExact) {
  for (const bool velocities : {true, false}) {
    const JointLog log = sample(velocities);
    const Table table = log.toTable("x");
    const Table back = parse(armopt::core::toCsv(table.names, table.values));
    const JointLog read = JointLog::fromTable(back, 2, Velocities::Optional);
    EXPECT_EQ(read.t, log.t);
    EXPECT_EQ(read.q, log.q);
    EXPECT_EQ(read.qd, log.qd);
    EXPECT_EQ(read.u, log.u);
  }
}

TEST(JointLog, AppendedColumnsFollowTheCommonOnes) {
  Table table = sample(true).toTable("x");
  armopt::core::appendColumns(table, "q", Eigen::MatrixXd::Constant(3, 2, 7.0), "_ref");
  armopt::core::appendColumn(table, "node", Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(table.names.size(), 10u);
  EXPECT_EQ(table.names[7], "q1_ref");
  EXPECT_EQ(table.names[9], "node");
  EXPECT_EQ(table.values(1, 9), 1.0);
  EXPECT_EQ(table.units.size(), table.names.size());
  EXPECT_THROW(armopt::core::appendColumn(table, "x", Eigen::Vector2d(0, 1)), std::invalid_argument);
}

TEST(JointLog, FromTableRefusesWhatIsNotALogOfTheArm) {
  const std::string ok_row = "0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n";
  expectRefused(parse("t,q1,qd1,qd2,u1,u2,x\n" + ok_row), Velocities::Required, {"L.csv", "missing column 'q2'"});
  expectRefused(parse("t,q1,q2,u1,u2\n0,0,0,0,0\n1,0,0,0,0\n"), Velocities::Required,
                {"missing column 'qd1'", "a trajectory needs columns t, q1..q2, qd1..qd2"});
  expectRefused(parse("t,q1,q2,qd1,u1,u2,x\n" + ok_row), Velocities::Optional, {"'qd2'", "all of qd1..qd2 or none"});
  expectRefused(parse("t,q1,q2,qd1,qd2,u1,u2,u3\n0,0,0,0,0,0,0,0\n1,0,0,0,0,0,0,0\n"), Velocities::Required,
                {"'u3'", "another arm"});
  expectRefused(parse("t,q1,q2,qd1,qd2,u1,u2\n0,0,0,0,0,0,0\n"), Velocities::Required, {"at least two rows"});
  expectRefused(parse("t,q1,q2,qd1,qd2,u1,u2\n0,0,0,0,0,0,0\n0,0,0,0,0,0,0\n"), Velocities::Required,
                {"L.csv:3", "'t' does not increase"});
  Table in_memory = sample(true).toTable("memory");
  in_memory.values(2, 4) = std::numeric_limits<double>::infinity();
  expectRefused(in_memory, Velocities::Required, {"memory:4", "not finite"});
  EXPECT_THROW(JointLog::fromTable(sample(true).toTable(), 0, Velocities::Required), std::invalid_argument);
}

}  // namespace
