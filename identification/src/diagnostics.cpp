#include "armopt/identification/diagnostics.hpp"

#include "armopt/identification/local_polynomial.hpp"

#include "armopt/core/io.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace armopt::identification {
namespace {


// A p-value as text; below double precision's resolution of 1 - P it is only a bound.
std::string pValue(double p) { return p < 1e-16 ? std::string("p < 1e-16") : "p = " + core::shortNumber(p, 2); }

// Regularised lower incomplete gamma P(a, x) by its series (x < a + 1) and upper Q(a, x) by
// Lentz's continued fraction otherwise (Numerical Recipes' gser/gcf): both converge quickly there.
double lowerGammaSeries(double a, double x) {
  double ap = a, del = 1.0 / a, sum = del;
  for (int i = 0; i < 100000; ++i) {
    ap += 1.0;
    del *= x / ap;
    sum += del;
    if (std::abs(del) < std::abs(sum) * 1e-16) break;
  }
  return sum * std::exp(-x + a * std::log(x) - std::lgamma(a));
}

double upperGammaFraction(double a, double x) {
  constexpr double tiny = 1e-300;
  double b = x + 1.0 - a, c = 1.0 / tiny, d = 1.0 / b, h = d;
  for (int i = 1; i < 100000; ++i) {
    const double an = -i * (i - a);
    b += 2.0;
    d = an * d + b;
    if (std::abs(d) < tiny) d = tiny;
    c = b + an / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1.0 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1.0) < 1e-16) break;
  }
  return std::exp(-x + a * std::log(x) - std::lgamma(a)) * h;
}

double normalUpperTail(double z) { return 0.5 * std::erfc(z / std::sqrt(2.0)); }

}  // namespace

double chiSquareSurvival(double x, double dof) {
  if (!(dof > 0.0)) throw std::invalid_argument("chiSquareSurvival: dof must be > 0");
  if (!(x > 0.0)) return 1.0;
  const double a = 0.5 * dof, h = 0.5 * x;
  return h < a + 1.0 ? 1.0 - lowerGammaSeries(a, h) : upperGammaFraction(a, h);
}

double chiSquareQuantile(double probability, double dof) {
  if (!(probability > 0.0 && probability < 1.0)) throw std::invalid_argument("chiSquareQuantile: need 0 < p < 1");
  double lo = 0.0, hi = std::max(1.0, dof);
  while (1.0 - chiSquareSurvival(hi, dof) < probability) hi *= 2.0;
  for (int i = 0; i < 200 && hi - lo > 1e-12 * hi; ++i) {
    const double mid = 0.5 * (lo + hi);
    (1.0 - chiSquareSurvival(mid, dof) < probability ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double sidakLevel(double family_level, int tests) {
  if (tests <= 0) return family_level;
  return 1.0 - std::pow(1.0 - family_level, 1.0 / tests);
}

LjungBox ljungBox(const Eigen::Ref<const Eigen::VectorXd>& series, int lags) {
  const int N = static_cast<int>(series.size());
  LjungBox lb;
  lb.lags = std::max(1, std::min(lags, N / 4));
  if (N < 8) return lb;
  const double mean = series.mean();
  const Eigen::VectorXd e = series.array() - mean;
  const double c0 = e.squaredNorm();
  if (!(c0 > 0.0)) return lb;
  double q = 0.0;
  for (int k = 1; k <= lb.lags; ++k) {
    const double rho = e.head(N - k).dot(e.tail(N - k)) / c0;
    q += rho * rho / (N - k);
  }
  lb.statistic = static_cast<double>(N) * (N + 2.0) * q;
  lb.p_value = chiSquareSurvival(lb.statistic, lb.lags);
  return lb;
}

SmootherNoise smootherNoise(const Eigen::VectorXd& t, const Eigen::MatrixXd& y, int degree, int width) {
  const int N = static_cast<int>(t.size()), c = static_cast<int>(y.cols());
  SmootherNoise out;
  out.variance = Eigen::VectorXd::Constant(c, std::numeric_limits<double>::quiet_NaN());
  if (N < width + 2 || y.rows() != N) return out;
  LocalPolynomialFit fit(degree, 0, width);
  // D: row k holds the residual weights e_k - (fit at k) on the window starting at first[k].
  Eigen::MatrixXd D(N, width);
  std::vector<int> first(static_cast<std::size_t>(N));
  Eigen::VectorXd x(width), ssr = Eigen::VectorXd::Zero(c);
  double trace = 0.0;
  for (int k = 0; k < N; ++k) {
    const int a = first[k] = windowStart(k, width, N);
    const double tau = std::max(t[a + width - 1] - t[a], 1e-300) / 2.0;
    for (int r = 0; r < width; ++r) x[r] = (t[a + r] - t[k]) / tau;
    D.row(k) = -fit.weights(x).row(0);
    D(k, k - a) += 1.0;
    trace += D.row(k).squaredNorm();
    for (int j = 0; j < c; ++j) {
      const double r = D.row(k).dot(y.col(j).segment(a, width));
      ssr[j] += r * r;
    }
  }
  // tr(B^2) = sum over pairs of rows of (D_k . D_l)^2; rows overlap only within a window.
  double trace2 = 0.0;
  for (int k = 0; k < N; ++k)
    for (int l = k; l < N && first[l] < first[k] + width; ++l) {
      const int lo = first[l], hi = first[k] + width;  // overlap [lo, hi) of the two windows
      double dot = 0.0;
      for (int s = lo; s < hi && s < first[l] + width; ++s) dot += D(k, s - first[k]) * D(l, s - first[l]);
      trace2 += (l == k ? 1.0 : 2.0) * dot * dot;
    }
  out.variance = ssr / trace;
  out.concentration = trace2 / (trace * trace);
  return out;
}

namespace {

// Tests 1 and 2 on one channel.
ChannelDiagnostic testChannel(const std::string& name, const Eigen::Ref<const Eigen::VectorXd>& residual,
                              double smoother_variance, double concentration, double sigma, double dof_fraction,
                              double clip) {
  ChannelDiagnostic ch;
  ch.channel = name;
  ch.tested = true;
  const int N = static_cast<int>(residual.size());
  if (clip > 0.0) {
    const double c = clip * sigma;
    ch.whiteness = ljungBox(residual.cwiseMax(-c).cwiseMin(c));
  } else {
    ch.whiteness = ljungBox(residual);
  }
  const double variance = residual.squaredNorm() / (N * std::max(dof_fraction, 1e-6));
  const double spread2 = 2.0 * (concentration - 1.0 / N);
  if (clip <= 0.0 && smoother_variance > 0.0 && spread2 > 0.0) {
    ch.noise_ratio = std::sqrt(variance / smoother_variance);
    const double z = (variance / smoother_variance - 1.0) / std::sqrt(spread2);
    ch.noise_p_value = normalUpperTail(z);
  }
  return ch;
}

}  // namespace

ResidualDiagnostics diagnoseResiduals(const DiagnosticsInput& in) {
  ResidualDiagnostics out;
  const Eigen::MatrixXd& rq = *in.residual_q;
  const bool has_qd = in.residual_qd && in.residual_qd->cols() > 0;
  const int n = static_cast<int>(rq.cols());
  const bool robust = in.clip > 0.0;
  // Test 3 with given noise levels.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.chi_square_q = out.chi_square_qd = nan;
  int chi_tests = 0;
  auto chiSquare = [&](const Eigen::MatrixXd& r, double sigma, double& reduced, double& p) {
    const double dof = static_cast<double>(r.size()) * in.dof_fraction;
    const double chi = r.squaredNorm() / (sigma * sigma);
    reduced = chi / dof;
    const double upper = chiSquareSurvival(chi, dof);
    p = std::min(1.0, 2.0 * std::min(upper, 1.0 - upper));
    ++chi_tests;
  };
  if (!robust && in.sigma_q_given) chiSquare(rq, in.sigma_q, out.chi_square_q, out.chi_square_p_q);
  if (!robust && has_qd && in.sigma_qd_given)
    chiSquare(*in.residual_qd, in.sigma_qd, out.chi_square_qd, out.chi_square_p_qd);

  // Tests 1 and 2 per channel.
  const int groups = (in.skip_q ? 0 : 1) + (has_qd && !in.skip_qd ? 1 : 0);
  const int tests = groups * n * (robust ? 1 : 2);
  out.per_test_level = sidakLevel(1.0 - (1.0 - in.false_alarm_rate) / std::pow(1.0 - kChiSquareLevel, chi_tests), tests);
  auto group = [&](const char* prefix, const Eigen::MatrixXd& measured, const Eigen::MatrixXd& r, double sigma,
                   bool skip) {
    const SmootherNoise sm = skip || robust ? SmootherNoise{} : smootherNoise(*in.t, measured);
    for (int i = 0; i < n; ++i) {
      const std::string name = prefix + std::to_string(i + 1);
      if (skip) {
        ChannelDiagnostic ch;
        ch.channel = name;
        out.channels.push_back(ch);
        continue;
      }
      const double v = sm.variance.size() ? sm.variance[i] : nan;
      ChannelDiagnostic ch = testChannel(name, r.col(i), v, sm.concentration, sigma, in.dof_fraction, in.clip);
      ch.white = !(ch.whiteness.p_value < out.per_test_level) && !(ch.noise_p_value < out.per_test_level);
      out.channels.push_back(ch);
    }
  };
  group("q", *in.measured_q, rq, in.sigma_q, in.skip_q);
  if (has_qd) group("qd", *in.measured_qd, *in.residual_qd, in.sigma_qd, in.skip_qd);

  std::vector<std::string> parts;
  for (const ChannelDiagnostic& ch : out.channels) {
    if (!ch.tested || ch.white) continue;
    std::string s = ch.channel + " (";
    if (ch.whiteness.p_value < out.per_test_level)
      s += "Ljung-Box Q = " + core::shortNumber(ch.whiteness.statistic, 3) + " over " + std::to_string(ch.whiteness.lags) +
           " lags, " + pValue(ch.whiteness.p_value);
    if (ch.noise_p_value < out.per_test_level) {
      if (s.back() != '(') s += "; ";
      s += "residuals " + core::shortNumber(ch.noise_ratio, 3) + " times the short-window smoother's noise level, " +
           pValue(ch.noise_p_value);
    }
    parts.push_back(s + ")");
  }
  if (!parts.empty()) {
    std::string list;
    for (std::size_t i = 0; i < parts.size(); ++i) list += (i ? ", " : "") + parts[i];
    out.warnings.push_back(
        "the residuals are not white noise in " + list + ", at the per-channel level " +
        core::shortNumber(out.per_test_level, 2) + " (" + core::shortNumber(100.0 * in.false_alarm_rate, 3) +
        " % false alarms per log): the model or the log is wrong (unmodelled dynamics such as another friction "
        "law, inputs not logged at every change, wrong time stamps), and the standard errors, which assume white "
        "noise, are too small");
  }
  auto chiWarning = [&](const char* what, const char* option, double reduced, double p, double dof) {
    if (!(p < kChiSquareLevel)) return;
    const double lo = chiSquareQuantile(0.5 * kChiSquareLevel, dof) / dof;
    const double hi = chiSquareQuantile(1.0 - 0.5 * kChiSquareLevel, dof) / dof;
    out.warnings.push_back(std::string("the ") + what + " residuals are " + core::shortNumber(std::sqrt(reduced), 3) + " times " +
                           option + " (reduced chi-square " + core::shortNumber(reduced, 4) + ", outside [" +
                           core::shortNumber(lo, 4) + ", " + core::shortNumber(hi, 4) + "], its 0.1 % two-sided range for " +
                           core::fixedNumber(dof, 0) + " degrees of freedom): the given noise level (or the model) is off, "
                           "and the standard errors, which assume it, are too " + (reduced > 1.0 ? "small" : "large"));
  };
  if (!robust && in.sigma_q_given)
    chiWarning("angle", "--sigma-q", out.chi_square_q, out.chi_square_p_q, rq.size() * in.dof_fraction);
  if (!robust && has_qd && in.sigma_qd_given)
    chiWarning("velocity", "--sigma-qd", out.chi_square_qd, out.chi_square_p_qd,
               in.residual_qd->size() * in.dof_fraction);
  return out;
}

}  // namespace armopt::identification
