#include "armopt/core/integrators.hpp"

#include "armopt/core/io.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace armopt::core {

double leftLimit(double t) { return std::nextafter(t, -std::numeric_limits<double>::infinity()); }

RungeKutta4::RungeKutta4(int n) : n_(n) {
  if (n < 1) throw std::invalid_argument("RungeKutta4: the state size must be >= 1, got " + std::to_string(n));
  k1_.setZero(n);
  k2_.setZero(n);
  k3_.setZero(n);
  k4_.setZero(n);
  tmp_.setZero(n);
}

void Dopri5Options::validate() const {
  auto bad = [](const std::string& field, double value, const std::string& need) {
    throw std::invalid_argument("Dopri5Options::" + field + " = " + formatNumber(value) + ": " + need);
  };
  if (!(rtol >= 0.0) || !std::isfinite(rtol)) bad("rtol", rtol, "must be finite and >= 0");
  if (!(atol >= 0.0) || !std::isfinite(atol)) bad("atol", atol, "must be finite and >= 0");
  if (!(rtol > 0.0 || atol > 0.0)) bad("atol", atol, "rtol and atol cannot both be 0");
  // Below ~1e-15 relative, rounding errors of the stages exceed the requested error.
  if (rtol > 0.0 && rtol < 1e-15) bad("rtol", rtol, "below 1e-15 the tolerance is under rounding error");
  if (!(safety > 0.0 && safety <= 1.0)) bad("safety", safety, "must be in (0, 1]");
  if (!(min_factor > 0.0 && min_factor <= 1.0)) bad("min_factor", min_factor, "must be in (0, 1]");
  if (!(max_factor >= 1.0) || !std::isfinite(max_factor)) bad("max_factor", max_factor, "must be finite and >= 1");
  if (!(beta >= 0.0 && beta <= 0.2)) bad("beta", beta, "must be in [0, 0.2] (dopri5.f)");
  if (!(initial_step >= 0.0) || !std::isfinite(initial_step)) bad("initial_step", initial_step, "must be finite and >= 0 (0 = automatic)");
  if (!(max_step > 0.0)) bad("max_step", max_step, "must be > 0");
  if (max_steps < 1) bad("max_steps", static_cast<double>(max_steps), "must be >= 1");
}

Dopri5::Dopri5(int n, const Dopri5Options& options) : n_(n), opt_(options) {
  if (n < 1) throw std::invalid_argument("Dopri5: the state size must be >= 1, got " + std::to_string(n));
  opt_.validate();
  for (Eigen::VectorXd* v : {&k1_, &k2_, &k3_, &k4_, &k5_, &k6_, &k7_, &arg_, &xnew_, &err_, &r1_, &r2_, &r3_, &r4_,
                             &r5_, &xout_})
    v->setZero(n);
}

void Dopri5::setOptions(const Dopri5Options& options) {
  options.validate();
  opt_ = options;
}

double Dopri5::errorNorm(const Eigen::VectorXd& x_old, const Eigen::VectorXd& x_new) const {
  double sum = 0.0;
  for (int i = 0; i < n_; ++i) {
    const double sk = opt_.atol + opt_.rtol * std::max(std::abs(x_old[i]), std::abs(x_new[i]));
    const double e = err_[i] / sk;
    sum += e * e;
  }
  return std::sqrt(sum / n_);
}

void Dopri5::prepareDense(const Eigen::VectorXd& x, double h) {
  // dopri5.f, after an accepted step from x to xnew: CONT(1..5), from k1 = f(t, x), the stages and
  // k7 = f(t + h, xnew). The interpolant matches x, xnew and both end derivatives (a cubic
  // Hermite part, r1..r4) plus the 4th-order correction r5.
  namespace c = dopri5_coefficients;
  for (int i = 0; i < n_; ++i) {
    const double ydiff = xnew_[i] - x[i];
    const double bspl = h * k1_[i] - ydiff;
    r1_[i] = x[i];
    r2_[i] = ydiff;
    r3_[i] = bspl;
    r4_[i] = ydiff - h * k7_[i] - bspl;
    r5_[i] = h * (c::d1 * k1_[i] + c::d3 * k3_[i] + c::d4 * k4_[i] + c::d5 * k5_[i] + c::d6 * k6_[i] +
                  c::d7 * k7_[i]);
  }
}

void Dopri5::denseOutput(double t, Eigen::VectorXd& out) const {
  const double h = h_last_;
  const double s = h > 0.0 ? (t - t_old_) / h : 0.0;
  const double s1 = 1.0 - s;
  out = r1_ + s * (r2_ + s1 * (r3_ + s * (r4_ + s1 * r5_)));
}

void Dopri5::throwTooManySteps(double t, double t1) const {
  throw IntegrationError("Dopri5: more than max_steps = " + std::to_string(opt_.max_steps) +
                             " steps in one integration, stopped at t = " + formatNumber(t) + " of t1 = " +
                             formatNumber(t1) + " (rtol = " + formatNumber(opt_.rtol) + ", atol = " +
                             formatNumber(opt_.atol) +
                             "); raise max_steps, loosen the tolerances, or check the model for stiffness",
                         t);
}

void Dopri5::throwUnderflow(double t, double h, bool nonfinite) const {
  if (nonfinite)
    throw IntegrationError("Dopri5: step size underflow at t = " + formatNumber(t) + " (h = " + formatNumber(h) +
                               "): the state becomes non-finite (overflow) on every step tried, the solution blows "
                               "up there; check the model's parameters and the initial state",
                           t);
  throw IntegrationError("Dopri5: step size underflow at t = " + formatNumber(t) + " (h = " + formatNumber(h) +
                             "): the solution is probably singular or blowing up there, or the problem is stiff",
                         t);
}

void Dopri5::throwNonFinite(double t, const Eigen::VectorXd& x) const {
  throw IntegrationError("Dopri5: the right-hand side is not finite at t = " + formatNumber(t) +
                             " (state max |x_i| = " + formatNumber(x.cwiseAbs().maxCoeff()) +
                             "): the dynamics overflowed or the parameters are not physical; stopped there",
                         t);
}

}  // namespace armopt::core
