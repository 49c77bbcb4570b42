// Shared by the control tests: seeded random matrices and a relative difference.
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <random>

namespace armopt::control::test {

inline Eigen::MatrixXd gaussian(int rows, int cols, std::mt19937& rng) {
  std::normal_distribution<double> d(0.0, 1.0);
  Eigen::MatrixXd M(rows, cols);
  for (int j = 0; j < cols; ++j)
    for (int i = 0; i < rows; ++i) M(i, j) = d(rng);
  return M;
}

inline double relative(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).norm() / std::max(b.norm(), 1e-300);
}

}  // namespace armopt::control::test
