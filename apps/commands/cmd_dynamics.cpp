// `armopt dynamics --model M --states S.csv [--out O.csv] [--json]`
//
// For every row of S.csv (columns q1..qn, qd1..qdn, u1..un found by name, in any order; other
// columns ignored; t not needed) the seed's constraint formulation (constraintDynamics) gives the
// accelerations and the joint reaction loads: columns qdd1..qddn, then fi_x, fi_y, fi_z, ri_1, ri_2
// for i = 1..n (docs/formats.md, "Tables"). The table goes to stdout, or whole to O.csv with --out.
#include "armopt/app/command.hpp"
#include "armopt/dynamics/constraint_dynamics.hpp"
#include "armopt/dynamics/data.hpp"
#include "armopt/core/io.hpp"
#include "armopt/dynamics/model.hpp"

#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

namespace ad = armopt::dynamics;

struct DynamicsOptions {
  std::string model;
  std::string states;
  std::string columns;
  std::string out;
};

std::string indexed(const char* prefix, int i, const char* suffix = "") {
  std::string s(prefix);
  s += std::to_string(i);
  s += suffix;
  return s;
}

int runDynamics(const DynamicsOptions& o, const armopt::app::GlobalOptions& global) {
  if (!o.out.empty()) armopt::app::requireOutputPath(o.out, "--out");
  armopt::app::requireDistinctFiles({{"--model", o.model}, {"--states", o.states}}, {{"--out", o.out}});
  const ad::Model model = ad::loadModel(o.model);
  const int n = model.nq();
  const armopt::core::Table table = armopt::core::readCsv(o.states, armopt::app::csvOptions(o.columns));

  // The state and input columns, found by name; a column for joint n+1 means the table was made
  // for another arm, which would otherwise be silently misread.
  for (const char* p : {"q", "qd", "u"}) {
    for (int i = 1; i <= n; ++i)
      if (!table.has(indexed(p, i)))
        throw std::invalid_argument(table.source + ": missing column '" + indexed(p, i) + "' (the model " +
                                    o.model + " has " + std::to_string(n) + " joints: columns q1..q" +
                                    std::to_string(n) + ", qd1..qd" + std::to_string(n) + ", u1..u" +
                                    std::to_string(n) + " are needed)");
    if (table.has(indexed(p, n + 1)))
      throw std::invalid_argument(table.source + ": has column '" + indexed(p, n + 1) + "' but the model " + o.model +
                                  " has " + std::to_string(n) + " joints: is this table for another arm?");
  }
  const Eigen::MatrixXd Q = table.columns("q", n);
  const Eigen::MatrixXd QD = table.columns("qd", n);
  const Eigen::MatrixXd U = table.columns("u", n);

  std::vector<std::string> names;
  for (int i = 1; i <= n; ++i) names.push_back(indexed("qdd", i));
  for (int i = 1; i <= n; ++i) {  // joint by joint: fi_x, fi_y, fi_z, ri_1, ri_2
    for (const char* s : {"_x", "_y", "_z"}) names.push_back(indexed("f", i, s));
    for (const char* s : {"_1", "_2"}) names.push_back(indexed("r", i, s));
  }

  const int rows = table.rows();
  Eigen::MatrixXd out(rows, 6 * n);
  ad::Data data(model);
  for (int r = 0; r < rows; ++r) {
    const Eigen::VectorXd q = Q.row(r).transpose();
    const Eigen::VectorXd qd = QD.row(r).transpose();
    const Eigen::VectorXd u = U.row(r).transpose();
    const Eigen::VectorXd& qdd = ad::constraintDynamics(model, data, q, qd, u);
    if (!qdd.allFinite())
      throw std::runtime_error(table.source + ":" + std::to_string(table.lineOf(r)) +
                               ": the dynamics are not finite at this state");
    out.row(r).head(n) = qdd.transpose();
    for (int i = 0; i < n; ++i) {
      out.block(r, n + 5 * i, 1, 3) = data.f[i].transpose();
      out.block(r, n + 5 * i + 3, 1, 2) = data.r[i].transpose();
    }
  }

  if (o.out.empty()) {
    if (global.json) {
      nlohmann::json j;
      j["columns"] = names;
      j["rows"] = rows;
      nlohmann::json values = nlohmann::json::array();
      for (int r = 0; r < rows; ++r) {
        std::vector<double> row(out.cols());
        for (Eigen::Index k = 0; k < out.cols(); ++k) row[k] = out(r, k);
        values.push_back(row);
      }
      j["values"] = std::move(values);
      armopt::app::printJson(j);
    } else {
      std::cout << armopt::core::toCsv(names, out) << std::flush;
    }
  } else {
    armopt::core::writeCsv(o.out, names, out);
    if (global.json) {
      armopt::app::printJson({{"out", o.out}, {"rows", rows}, {"columns", names}});
    }
  }
  return 0;
}

std::function<int()> setupDynamics(CLI::App& parent, armopt::app::GlobalOptions& global) {
  auto o = std::make_shared<DynamicsOptions>();
  CLI::App* sub = parent.add_subcommand(
      "dynamics",
      "Accelerations and joint reaction loads (the seed's constraint formulation) for every row of a "
      "table of states and torques");
  sub->add_option("--model", o->model, "model file (JSON, SI units)")->required()->type_name("M.json");
  sub->add_option("--states", o->states,
                  "CSV with columns q1..qn, qd1..qdn, u1..un (by name, any order; others ignored)")
      ->required()
      ->type_name("S.csv");
  sub->add_option("--out", o->out,
                  "write the result here (whole or not at all) instead of stdout; columns qdd1..qddn, then "
                  "fi_x, fi_y, fi_z, ri_1, ri_2 for i = 1..n")
      ->type_name("O.csv");
  armopt::app::addColumnsOption(*sub, o->columns);
  armopt::app::addJsonFlag(*sub, global);
  sub->footer(
      "Units: rad, rad/s, rad/s^2, N, N m. fi = force of link i-1 on link i in frame i-1; ri = the two "
      "components S_i^T tau_i of the constraint torque about the pin (docs/formats.md).\n");
  return [o, &global] { return runDynamics(*o, global); };
}

}  // namespace

ARMOPT_REGISTER_COMMAND("dynamics", setupDynamics);
