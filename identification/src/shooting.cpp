#include "armopt/identification/shooting.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace armopt::identification {

int substepsFor(double dt, double max_substep) {
  if (!(dt > 0.0) || !(max_substep > 0.0))
    throw std::invalid_argument("substepsFor: need dt > 0 and max_substep > 0");
  // The tiny relative slack keeps 0.01 / 0.002 from rounding up to 6 steps.
  return std::max(1, static_cast<int>(std::ceil(dt / max_substep * (1.0 - 1e-12))));
}

namespace {

dynamics::StepOptions stepOptions(const ParameterMap& map, dynamics::DerivativeMethod method) {
  dynamics::StepOptions o;
  o.method = method;
  o.friction_per_joint = map.stepFrictionPerJoint();
  return o;
}

void checkRange(const Log& log, int first, int last, Eigen::Index x0_size, int nx) {
  if (first < 0 || last < first || last >= log.samples())
    throw std::invalid_argument("ShootingSimulator: samples " + std::to_string(first) + ".." + std::to_string(last) +
                                " are outside the log's 0.." + std::to_string(log.samples() - 1));
  if (x0_size != nx)
    throw std::invalid_argument("ShootingSimulator: x0 has " + std::to_string(x0_size) + " entries, expected " +
                                std::to_string(nx));
}

}  // namespace

ShootingSimulator::ShootingSimulator(const ParameterMap& map, double max_substep, dynamics::DerivativeMethod method)
    : map_(&map), max_substep_(max_substep), step_(map.model(), stepOptions(map, method)) {
  if (!(max_substep > 0.0) || !std::isfinite(max_substep))
    throw std::invalid_argument("ShootingSimulator: max_substep must be a positive number of seconds");
  if (step_.np() != map.np()) throw std::logic_error("ShootingSimulator: parameter layouts of map and step differ");
  const int nx = step_.nx();
  x_ = xn_ = Eigen::VectorXd::Zero(nx);
  u_ = Eigen::VectorXd::Zero(step_.nu());
  phi_x_ = Eigen::MatrixXd::Zero(nx, nx);
  phi_u_ = Eigen::MatrixXd::Zero(nx, step_.nu());
  phi_p_ = Eigen::MatrixXd::Zero(nx, step_.np());
  sens_ = work_ = Eigen::MatrixXd::Zero(nx, nx + map.nf());
  setTheta(map.nominalTheta());
}

void ShootingSimulator::setTheta(const Eigen::VectorXd& theta) {
  map_->full(theta, p_);
  step_.setParameters(p_);
}

template <class Substep, class Record>
int ShootingSimulator::march(const Log& log, int first, int last, Substep&& substep, Record&& record) {
  int steps = 0;
  for (int k = first; k < last; ++k) {
    const double dt = log.t[k + 1] - log.t[k];
    const int m = substepsFor(dt, max_substep_);
    // Copied into a contiguous buffer: a row of the column-major log is strided, and the step's
    // Eigen::Ref<const VectorXd> argument would otherwise build a heap temporary per substep.
    u_ = log.u.row(k).transpose();
    for (int s = 0; s < m; ++s) substep(dt / m);
    steps += m;
    record(k + 1 - first);
  }
  return steps;
}

void ShootingSimulator::simulate(const Log& log, int first, int last, const Eigen::Ref<const Eigen::VectorXd>& x0,
                                 Eigen::MatrixXd& X) {
  const int nx = this->nx();
  checkRange(log, first, last, x0.size(), nx);
  X.resize(nx, last - first + 1);
  x_ = x0;
  X.col(0) = x_;
  steps_ = march(log, first, last, [&](double h) {
    step_.step(x_, u_, h, xn_);
    x_.swap(xn_);
  }, [&](int c) { X.col(c) = x_; });
}

void ShootingSimulator::simulate(const Log& log, int first, int last, const Eigen::Ref<const Eigen::VectorXd>& x0,
                                 Eigen::MatrixXd& X, Eigen::MatrixXd& S) {
  const int nx = this->nx(), nf = this->nf(), nc = nx + nf;
  checkRange(log, first, last, x0.size(), nx);
  const int count = last - first + 1;
  X.resize(nx, count);
  S.resize(nx, static_cast<Eigen::Index>(count) * nc);
  x_ = x0;
  sens_.setZero();
  sens_.leftCols(nx).setIdentity();
  X.col(0) = x_;
  S.leftCols(nc) = sens_;
  const Eigen::MatrixXd& G = map_->jacobian();
  steps_ = march(log, first, last, [&](double h) {
    step_.stepJacobian(x_, u_, h, xn_, phi_x_, phi_u_, phi_p_);
    work_.noalias() = phi_x_ * sens_;
    if (nf > 0) work_.rightCols(nf).noalias() += phi_p_ * G;
    sens_.swap(work_);
    x_.swap(xn_);
  }, [&](int c) {
    X.col(c) = x_;
    S.middleCols(static_cast<Eigen::Index>(c) * nc, nc) = sens_;
  });
}

}  // namespace armopt::identification
