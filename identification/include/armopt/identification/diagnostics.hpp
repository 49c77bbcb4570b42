// Model-error diagnostics of a fit's residuals: are they the white measurement noise the fit and
// its standard errors assume?
//
// For a correct model and log, the output-error residuals are the sensor noise less its
// projection on the p fitted directions: white to O(p / N), at the noise level. A wrong model
// (another friction law, unmodelled dynamics) or a wrong log (torques not logged at every change,
// wrong time stamps) leaves a smooth, systematic error in them instead, which is autocorrelated
// and raises them above the noise. Three tests look for that, per channel (q1..qn and, when
// logged, qd1..qdn):
//
// 1. Whiteness (Ljung & Box 1978, "On a measure of lack of fit in time series models",
//    Biometrika 65(2)): Q = N (N + 2) sum_{k=1..h} rho_k^2 / (N - k) on the normalised
//    autocorrelations rho_k of the channel's residuals, chi-square with h degrees of freedom for
//    white noise; h = `kLjungBoxLags` (10) lags, at most N / 4. (The p fitted parameters and the
//    initial state bias each rho_k by about -p / (n N): a shift of Q far below its spread.)
// 2. Noise level: the residuals' variance (corrected for the p unknowns) against a model-free
//    noise estimate, that of a short-window smoother (local cubics over 7 samples,
//    local_polynomial.hpp; residuals at the fits' centres over their expected share, the
//    leverage-corrected sum of squares). Both are quadratic forms in the same noise; their
//    difference has variance 2 sigma^4 (tr(B^2) / tr(B)^2 - 1/N) for the smoother's residual form
//    B (computed exactly from its weights); one-sided (the fit's residuals larger), normal
//    approximation. The smoother is slightly biased upwards by the motion's own curvature, which
//    only makes the test conservative.
// 3. With the noise level given (not estimated): the chi-square of each channel group (angles,
//    velocities), sum r^2 / sigma^2, against the chi-square distribution with m_c (1 - p / m)
//    degrees of freedom, two-sided at `kChiSquareLevel` (0.1 %).
//
// False alarms: the tests of 1 and 2 over all channels form one family whose level is
// `false_alarm_rate` (5 %) per log together with the chi-square tests of 3; each test of 1 and 2
// runs at the Sidak level (Sidak 1967, "Rectangular confidence regions for the means of
// multivariate normal distributions", JASA 62(318)) 1 - ((1 - alpha) / (1 - 0.001)^c)^(1 / K),
// K tests and c chi-square tests. Channels that look noise-free (a simulated log: the residuals
// are the estimator's integration error) are left out.
#pragma once

#include <Eigen/Core>

#include <string>
#include <vector>

namespace armopt::identification {

inline constexpr int kLjungBoxLags = 10;
inline constexpr double kChiSquareLevel = 1e-3;
// The short-window smoother of test 2: local cubics over 7 samples.
inline constexpr int kNoiseSmootherDegree = 3;
inline constexpr int kNoiseSmootherWidth = 7;

// Upper tail of the chi-square distribution with `dof` degrees of freedom at x (the regularised
// upper incomplete gamma function Q(dof / 2, x / 2), by its series or continued fraction).
double chiSquareSurvival(double x, double dof);
// Its quantile: the x with P(X <= x) = probability (bisection on the distribution function).
double chiSquareQuantile(double probability, double dof);
// Sidak's per-test level for `tests` independent tests at family level `family_level`.
double sidakLevel(double family_level, int tests);

struct LjungBox {
  double statistic = 0.0;  // Q
  int lags = 0;            // h
  double p_value = 1.0;    // P(chi2_h >= Q)
};
// Ljung-Box on a series (mean removed) with `lags` lags (at most N / 4, at least 1).
LjungBox ljungBox(const Eigen::Ref<const Eigen::VectorXd>& series, int lags = kLjungBoxLags);

// The short-window smoother's noise estimate for each column of y (samples at times t).
struct SmootherNoise {
  Eigen::VectorXd variance;  // per column: sum of centre residuals^2 / tr(B)
  double concentration = 0.0;  // tr(B^2) / tr(B)^2 (1 / N for independent residuals)
};
SmootherNoise smootherNoise(const Eigen::VectorXd& t, const Eigen::MatrixXd& y, int degree = kNoiseSmootherDegree,
                            int width = kNoiseSmootherWidth);

// One channel's tests.
struct ChannelDiagnostic {
  std::string channel;           // q1.., qd1..
  LjungBox whiteness;
  double noise_ratio = 1.0;      // residual std / the smoother's noise estimate
  double noise_p_value = 1.0;    // one-sided p-value of test 2 (1 when not run)
  bool tested = false;           // false: the channel looks noise-free, left out
  bool white = true;             // passed tests 1 and 2 at the per-test level
};

struct ResidualDiagnostics {
  std::vector<ChannelDiagnostic> channels;
  double per_test_level = 0.0;   // the Sidak level of tests 1 and 2
  // Test 3, per channel group (NaN when the noise level was estimated).
  double chi_square_q = 0.0, chi_square_qd = 0.0;  // reduced: chi-square / dof
  double chi_square_p_q = 1.0, chi_square_p_qd = 1.0;  // two-sided p-values
  std::vector<std::string> warnings;
};

struct DiagnosticsInput {
  const Eigen::VectorXd* t = nullptr;        // sample times
  const Eigen::MatrixXd* measured_q = nullptr, *measured_qd = nullptr;  // the log (qd: N x 0 without)
  const Eigen::MatrixXd* residual_q = nullptr, *residual_qd = nullptr;  // measured - simulated
  double sigma_q = 0.0, sigma_qd = 0.0;      // the noise levels of the fit
  bool sigma_q_given = false, sigma_qd_given = false;
  bool skip_q = false, skip_qd = false;      // channel group looks noise-free
  double dof_fraction = 1.0;                 // 1 - p / m
  double false_alarm_rate = 0.05;
  // Robust loss: whiteness of the residuals clipped at this many noise levels (a memoryless
  // transform keeps white noise white and tames outliers), and no tests 2 and 3 (sums of squares).
  double clip = 0.0;
};
ResidualDiagnostics diagnoseResiduals(const DiagnosticsInput& input);

}  // namespace armopt::identification
