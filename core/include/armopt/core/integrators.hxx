#pragma once

#include <algorithm>
#include <cmath>
#include <string>

namespace armopt::core {

namespace dopri5_coefficients {
// Dormand & Prince (1980), Hairer-Nørsett-Wanner I, Table 5.2; the values of dopri5.f.
inline constexpr double c2 = 0.2, c3 = 0.3, c4 = 0.8, c5 = 8.0 / 9.0;
inline constexpr double a21 = 0.2;
inline constexpr double a31 = 3.0 / 40.0, a32 = 9.0 / 40.0;
inline constexpr double a41 = 44.0 / 45.0, a42 = -56.0 / 15.0, a43 = 32.0 / 9.0;
inline constexpr double a51 = 19372.0 / 6561.0, a52 = -25360.0 / 2187.0, a53 = 64448.0 / 6561.0,
                        a54 = -212.0 / 729.0;
inline constexpr double a61 = 9017.0 / 3168.0, a62 = -355.0 / 33.0, a63 = 46732.0 / 5247.0,
                        a64 = 49.0 / 176.0, a65 = -5103.0 / 18656.0;
// 5th-order weights (= the 7th row of A; b2 = b7 = 0).
inline constexpr double a71 = 35.0 / 384.0, a73 = 500.0 / 1113.0, a74 = 125.0 / 192.0,
                        a75 = -2187.0 / 6784.0, a76 = 11.0 / 84.0;
// Error weights: b - b_hat (5th minus embedded 4th order).
inline constexpr double e1 = 71.0 / 57600.0, e3 = -71.0 / 16695.0, e4 = 71.0 / 1920.0,
                        e5 = -17253.0 / 339200.0, e6 = 22.0 / 525.0, e7 = -1.0 / 40.0;
// Dense output (Hairer's continuous extension of order 4, dopri5.f).
inline constexpr double d1 = -12715105075.0 / 11282082432.0, d3 = 87487479700.0 / 32700410799.0,
                        d4 = -10690763975.0 / 1880347072.0, d5 = 701980252875.0 / 199316789632.0,
                        d6 = -1453857185.0 / 822651844.0, d7 = 69997945.0 / 29380423.0;
}  // namespace dopri5_coefficients

// ---------------------------------------------------------------------------------------------
// RungeKutta4

template <class Rhs>
void RungeKutta4::stepTo(Rhs&& rhs, double t, double t_next, double t_end_eval, Eigen::VectorXd& x) {
  const double h = t_next - t;
  const double t_half = t + 0.5 * h;
  rhs(t, x, k1_);
  tmp_ = x + (0.5 * h) * k1_;
  rhs(t_half, tmp_, k2_);
  tmp_ = x + (0.5 * h) * k2_;
  rhs(t_half, tmp_, k3_);
  tmp_ = x + h * k3_;
  rhs(t_end_eval, tmp_, k4_);
  x += (h / 6.0) * (k1_ + 2.0 * k2_ + 2.0 * k3_ + k4_);
  stats_.steps += 1;
  stats_.accepted += 1;
  stats_.evaluations += 4;
}

template <class Rhs>
void RungeKutta4::step(Rhs&& rhs, double t, double h, Eigen::VectorXd& x) {
  if (x.size() != n_)
    throw std::invalid_argument("RungeKutta4::step: x has " + std::to_string(x.size()) + " entries, the integrator " +
                                std::to_string(n_));
  stepTo(rhs, t, t + h, t + h, x);
}

template <class Rhs>
void RungeKutta4::integrate(Rhs&& rhs, double t0, double t1, int steps, Eigen::VectorXd& x) {
  if (x.size() != n_)
    throw std::invalid_argument("RungeKutta4::integrate: x has " + std::to_string(x.size()) +
                                " entries, the integrator " + std::to_string(n_));
  if (steps < 1) throw std::invalid_argument("RungeKutta4::integrate: steps must be >= 1, got " + std::to_string(steps));
  if (!(t1 >= t0) || !std::isfinite(t0) || !std::isfinite(t1))
    throw std::invalid_argument("RungeKutta4::integrate: need finite t0 <= t1");
  if (t1 == t0) return;
  const double span = t1 - t0;
  for (int k = 0; k < steps; ++k) {
    const double ta = t0 + span * (static_cast<double>(k) / steps);
    const bool last = k + 1 == steps;
    const double tb = last ? t1 : t0 + span * (static_cast<double>(k + 1) / steps);
    stepTo(rhs, ta, tb, last ? leftLimit(t1) : tb, x);
  }
}

// ---------------------------------------------------------------------------------------------
// Dopri5

template <class Rhs>
double Dopri5::initialStep(Rhs& rhs, double t, const Eigen::VectorXd& x, double h_max, double t_eval_max) {
  // HINIT of dopri5.f (iord = 5): h0 = 0.01 |x| / |f| (an Euler step small against the solution),
  // an Euler step to estimate |x''|, then h1 with h1^5 max(|f|, |x''|) = 0.01; h = min(100 h0, h1).
  // k1_ holds f(t, x); k2_ and arg_ are scratch (the norms are unnormalized sums, as in dopri5.f).
  double dnf = 0.0, dny = 0.0;
  for (int i = 0; i < n_; ++i) {
    const double sk = opt_.atol + opt_.rtol * std::abs(x[i]);
    dnf += (k1_[i] / sk) * (k1_[i] / sk);
    dny += (x[i] / sk) * (x[i] / sk);
  }
  double h = (dnf <= 1e-10 || dny <= 1e-10) ? 1e-6 : std::sqrt(dny / dnf) * 0.01;
  h = std::min(h, h_max);
  arg_ = x + h * k1_;
  rhs(std::min(t + h, t_eval_max), static_cast<const Eigen::VectorXd&>(arg_), k2_);
  stats_.evaluations += 1;
  double der2 = 0.0;
  for (int i = 0; i < n_; ++i) {
    const double sk = opt_.atol + opt_.rtol * std::abs(x[i]);
    const double d = (k2_[i] - k1_[i]) / sk;
    der2 += d * d;
  }
  der2 = std::sqrt(der2) / h;
  const double der12 = std::max(std::abs(der2), std::sqrt(dnf));
  const double h1 = der12 <= 1e-15 ? std::max(1e-6, h * 1e-3) : std::pow(0.01 / der12, 1.0 / 5.0);
  return std::min({100.0 * h, h1, h_max});
}

template <class Rhs>
void Dopri5::integrate(Rhs&& rhs, double t0, double t1, Eigen::VectorXd& x, std::span<const double> breakpoints) {
  integrate(rhs, t0, t1, x, std::span<const double>{}, [](double, const Eigen::VectorXd&) {}, breakpoints);
}

template <class Rhs, class Observer>
void Dopri5::integrate(Rhs&& rhs, double t0, double t1, Eigen::VectorXd& x, std::span<const double> outputs,
                       Observer&& observer, std::span<const double> breakpoints) {
  namespace c = dopri5_coefficients;
  if (x.size() != n_)
    throw std::invalid_argument("Dopri5::integrate: x has " + std::to_string(x.size()) + " entries, the integrator " +
                                std::to_string(n_));
  if (!std::isfinite(t0) || !std::isfinite(t1) || !(t1 >= t0))
    throw std::invalid_argument("Dopri5::integrate: need finite t0 <= t1 (got t0 = " + std::to_string(t0) +
                                ", t1 = " + std::to_string(t1) + "); only forward integration is supported");
  if (!x.allFinite()) throw std::invalid_argument("Dopri5::integrate: the initial state is not finite");
  for (std::size_t k = 0; k < outputs.size(); ++k) {
    if (!(outputs[k] >= t0 && outputs[k] <= t1))
      throw std::invalid_argument("Dopri5::integrate: output time " + std::to_string(outputs[k]) +
                                  " is outside [t0, t1] = [" + std::to_string(t0) + ", " + std::to_string(t1) + "]");
    if (k > 0 && outputs[k] < outputs[k - 1])
      throw std::invalid_argument("Dopri5::integrate: output times must not decrease (index " + std::to_string(k) + ")");
  }
  for (std::size_t k = 1; k < breakpoints.size(); ++k)
    if (!(breakpoints[k] > breakpoints[k - 1]))
      throw std::invalid_argument("Dopri5::integrate: breakpoints must increase strictly (index " + std::to_string(k) + ")");

  std::size_t next_out = 0;
  while (next_out < outputs.size() && outputs[next_out] == t0) observer(outputs[next_out++], static_cast<const Eigen::VectorXd&>(x));
  t_old_ = t_new_ = t0;
  if (t1 == t0) return;

  // The first breakpoint strictly after t0 (and before t1) ends the first segment.
  std::size_t next_bp = static_cast<std::size_t>(
      std::upper_bound(breakpoints.begin(), breakpoints.end(), t0) - breakpoints.begin());
  auto segmentEnd = [&]() { return next_bp < breakpoints.size() && breakpoints[next_bp] < t1 ? breakpoints[next_bp] : t1; };

  const double h_max = std::min(opt_.max_step, t1 - t0);
  double t = t0;
  double t_seg = segmentEnd();
  double t_eval_max = leftLimit(t_seg);  // evaluations stay in [segment start, t_seg)
  bool restart = true;                   // k1 must be evaluated (start, or after a breakpoint)
  bool first = true;
  double fac_old = 1e-4;  // PI controller memory (dopri5.f FACOLD)
  bool rejected_last = false;
  long steps_here = 0;
  bool nonfinite_trial = false;  // the last step tried overflowed (told by the underflow message)
  const double expo1 = 0.2 - opt_.beta * 0.75;
  const double eps = std::numeric_limits<double>::epsilon();

  for (;;) {
    if (restart) {
      rhs(t, static_cast<const Eigen::VectorXd&>(x), k1_);
      stats_.evaluations += 1;
      if (!k1_.allFinite()) throwNonFinite(t, x);
      if (first) {
        h_ = opt_.initial_step > 0.0 ? std::min(opt_.initial_step, h_max)
                                     : initialStep(rhs, t, x, std::min(h_max, t_seg - t), t_eval_max);
        first = false;
      }
      fac_old = 1e-4;
      rejected_last = false;
      restart = false;
    }
    if (steps_here >= opt_.max_steps) throwTooManySteps(t, t1);
    double h = std::min(h_, h_max);
    bool last = false;  // this step lands on the segment end (and so always makes progress)
    if (t + 1.01 * h >= t_seg) {
      h = t_seg - t;
      last = true;
    } else if (!(0.1 * h > std::abs(t) * eps) || !(h >= std::numeric_limits<double>::min())) {
      // dopri5.f's test: a step below ~10 ulp of t makes no progress (also catches h -> 0 or NaN).
      throwUnderflow(t, h, nonfinite_trial);
    }
    const double t_ph = last ? t_seg : t + h;
    const double t_end_eval = last ? t_eval_max : t_ph;
    ++steps_here;
    stats_.steps += 1;

    // Stages 2..7 (k1 = f(t, x) is known: FSAL).
    arg_ = x + (h * c::a21) * k1_;
    rhs(std::min(t + c::c2 * h, t_eval_max), static_cast<const Eigen::VectorXd&>(arg_), k2_);
    arg_ = x + h * (c::a31 * k1_ + c::a32 * k2_);
    rhs(std::min(t + c::c3 * h, t_eval_max), static_cast<const Eigen::VectorXd&>(arg_), k3_);
    arg_ = x + h * (c::a41 * k1_ + c::a42 * k2_ + c::a43 * k3_);
    rhs(std::min(t + c::c4 * h, t_eval_max), static_cast<const Eigen::VectorXd&>(arg_), k4_);
    arg_ = x + h * (c::a51 * k1_ + c::a52 * k2_ + c::a53 * k3_ + c::a54 * k4_);
    rhs(std::min(t + c::c5 * h, t_eval_max), static_cast<const Eigen::VectorXd&>(arg_), k5_);
    arg_ = x + h * (c::a61 * k1_ + c::a62 * k2_ + c::a63 * k3_ + c::a64 * k4_ + c::a65 * k5_);
    rhs(t_end_eval, static_cast<const Eigen::VectorXd&>(arg_), k6_);
    xnew_ = x + h * (c::a71 * k1_ + c::a73 * k3_ + c::a74 * k4_ + c::a75 * k5_ + c::a76 * k6_);
    rhs(t_end_eval, static_cast<const Eigen::VectorXd&>(xnew_), k7_);
    stats_.evaluations += 6;
    err_ = h * (c::e1 * k1_ + c::e3 * k3_ + c::e4 * k4_ + c::e5 * k5_ + c::e6 * k6_ + c::e7 * k7_);
    double err = errorNorm(x, xnew_);
    nonfinite_trial = !std::isfinite(err) || !xnew_.allFinite();
    if (nonfinite_trial) err = std::numeric_limits<double>::infinity();

    // Step-size proposal (dopri5.f): fac = err^expo1 / fac_old^beta / safety, bounded.
    const double fac11 = std::pow(err, expo1);
    if (err <= 1.0) {
      double fac = fac11 / std::pow(fac_old, opt_.beta);
      fac = std::max(1.0 / opt_.max_factor, std::min(1.0 / opt_.min_factor, fac / opt_.safety));
      double h_new = h / fac;
      fac_old = std::max(err, 1e-4);
      stats_.accepted += 1;
      prepareDense(x, h);
      x.swap(xnew_);
      k1_.swap(k7_);
      // The state is finite (checked above); a non-finite f there would make every later step fail.
      if (!k1_.allFinite()) throwNonFinite(t_ph, x);
      t_old_ = t;
      t_new_ = t_ph;
      h_last_ = h;
      t = t_ph;
      while (next_out < outputs.size() && outputs[next_out] <= t) {
        const double to = outputs[next_out++];
        if (to == t) {
          observer(to, static_cast<const Eigen::VectorXd&>(x));
        } else {
          denseOutput(to, xout_);
          observer(to, static_cast<const Eigen::VectorXd&>(xout_));
        }
      }
      if (rejected_last) h_new = std::min(h_new, h);
      rejected_last = false;
      if (last) {
        // A step that was shortened to land keeps the longer proposal it was cut from.
        h_ = std::max(h_new, std::min(h_, h_max));
        if (t >= t1) return;
        ++next_bp;
        t_seg = segmentEnd();
        t_eval_max = leftLimit(t_seg);
        restart = true;  // f may jump at the breakpoint: FSAL value is the left limit
      } else {
        h_ = h_new;
      }
    } else {
      // Rejected: shrink without the PI term (dopri5.f).
      h_ = h / std::min(1.0 / opt_.min_factor, fac11 / opt_.safety);
      rejected_last = true;
      stats_.rejected += 1;
    }
  }
}

}  // namespace armopt::core
