// Numbers and vectors into the JSON outputs (summary, duals, fit): a non-finite number is written
// as null, which is what nlohmann_json's dump does with NaN and infinity anyway, made explicit
// so readers can rely on it.
#pragma once

#include <cmath>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace armopt::core {

inline nlohmann::json jsonNumber(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

inline nlohmann::json jsonArray(const Eigen::Ref<const Eigen::VectorXd>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(jsonNumber(v[i]));
  return a;
}

}  // namespace armopt::core

namespace armopt::core {

// A matrix as an array of rows.
inline nlohmann::json jsonMatrix(const Eigen::Ref<const Eigen::MatrixXd>& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) rows.push_back(jsonArray(m.row(r).transpose()));
  return rows;
}

}  // namespace armopt::core
