// TVLQR: period-map Jacobians along the reference, the backward Riccati recursion, export.
#include "armopt/control/tvlqr.hpp"
#include "armopt/control/parallel.hpp"

#include "riccati_internal.hpp"

#include "armopt/core/io.hpp"
#include "armopt/core/json.hpp"

#include <Eigen/Cholesky>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace armopt::control {
namespace {

void requireWeights(const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                    const Eigen::Ref<const Eigen::MatrixXd>& Qf, int nx, int nu, const std::string& who) {
  const auto sized = [](const Eigen::Ref<const Eigen::MatrixXd>& M, int n) { return M.rows() == n && M.cols() == n; };
  if (!sized(Q, nx) || !sized(Qf, nx) || !sized(R, nu))
    throw std::invalid_argument(who + ": Q and Qf must be " + std::to_string(nx) + " x " + std::to_string(nx) +
                                " and R " + std::to_string(nu) + " x " + std::to_string(nu));
  const auto symmetric = [](const Eigen::Ref<const Eigen::MatrixXd>& M) {
    return (M - M.transpose()).norm() <= 1e-10 * std::max(1.0, M.norm());
  };
  if (!symmetric(Q) || !symmetric(R) || !symmetric(Qf))
    throw std::invalid_argument(who + ": Q, R and Qf must be symmetric");
  const auto minEigen = [](const Eigen::Ref<const Eigen::MatrixXd>& M) {
    return internal::symmetricEigenvalues(M).minCoeff();
  };
  if (minEigen(Q) < -1e-12 * std::max(1.0, Q.norm()) || minEigen(Qf) < -1e-12 * std::max(1.0, Qf.norm()))
    throw std::invalid_argument(who + ": Q and Qf must be positive semi-definite (a negative weight rewards deviation)");
  if (!(minEigen(R) > 0.0)) throw std::invalid_argument(who + ": R must be positive definite (every torque costs)");
}

nlohmann::json rows(const Eigen::MatrixXd& M) {
  nlohmann::json a = nlohmann::json::array();
  for (Eigen::Index i = 0; i < M.rows(); ++i) a.push_back(core::jsonArray(M.row(i).transpose()));
  return a;
}

// The backward recursion from out.S[N] on NX x NX and NU x NU matrices (Eigen::Dynamic: any
// size). Fixed sizes let Eigen unroll the small products and solve of the 3-joint arm on the
// stack instead of allocating temporaries at each step.
template <int NX, int NU>
void riccatiRecursion(const std::vector<Eigen::MatrixXd>& A, const std::vector<Eigen::MatrixXd>& B,
                      const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                      FiniteHorizonLqr& out) {
  using MatX = Eigen::Matrix<double, NX, NX>;
  using MatU = Eigen::Matrix<double, NU, NU>;
  using MatXU = Eigen::Matrix<double, NX, NU>;
  using MatUX = Eigen::Matrix<double, NU, NX>;
  const Eigen::Index nx = Q.rows(), nu = R.rows();
  const MatX Qm = Q;
  const MatU Rm = R;
  MatX S1 = out.S.back(), S(nx, nx), Acl(nx, nx);
  MatXU SB(nx, nu);
  MatU H(nu, nu);
  MatUX K(nu, nx);
  Eigen::LDLT<MatU> ldlt(nu);
  for (std::size_t k = A.size(); k-- > 0;) {
    const Eigen::Map<const MatX> Ak(A[k].data(), nx, nx);
    const Eigen::Map<const MatXU> Bk(B[k].data(), nx, nu);
    SB.noalias() = S1 * Bk;
    H = Rm;
    H.noalias() += Bk.transpose() * SB;
    ldlt.compute(H);
    K = ldlt.solve(SB.transpose() * Ak);
    Acl = Ak;
    Acl.noalias() -= Bk * K;
    S = Qm;
    S.noalias() += (K.transpose() * Rm) * K;
    S.noalias() += (Acl.transpose() * S1) * Acl;
    S1 = 0.5 * (S + S.transpose());
    out.K[k] = K;
    out.S[k] = S1;
  }
}

}  // namespace

Eigen::MatrixXd defaultTrackingQ(int joints) {
  Eigen::VectorXd d(2 * joints);
  d << Eigen::VectorXd::Constant(joints, 100.0), Eigen::VectorXd::Constant(joints, 1.0);
  return d.asDiagonal();
}

Eigen::MatrixXd defaultTrackingR(int joints) { return Eigen::MatrixXd::Identity(joints, joints); }

FiniteHorizonLqr finiteHorizonDiscreteLqr(const std::vector<Eigen::MatrixXd>& A, const std::vector<Eigen::MatrixXd>& B,
                                         const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                         const Eigen::Ref<const Eigen::MatrixXd>& R,
                                         const Eigen::Ref<const Eigen::MatrixXd>& Qf) {
  const std::string who = "finiteHorizonDiscreteLqr";
  const int nx = static_cast<int>(Q.rows()), nu = static_cast<int>(R.rows());
  requireWeights(Q, R, Qf, nx, nu, who);
  if (A.size() != B.size()) throw std::invalid_argument(who + ": one B_k per A_k");
  const std::size_t N = A.size();
  for (std::size_t k = 0; k < N; ++k)
    if (A[k].rows() != nx || A[k].cols() != nx || B[k].rows() != nx || B[k].cols() != nu)
      throw std::invalid_argument(who + ": A_" + std::to_string(k) + " must be nx x nx and B_" + std::to_string(k) +
                                  " nx x nu (Q and R give the sizes)");
  FiniteHorizonLqr out;
  out.K.resize(N);
  out.S.resize(N + 1);
  out.S[N] = 0.5 * (Qf + Qf.transpose());
  if (nx == 6 && nu == 3)
    riccatiRecursion<6, 3>(A, B, Q, R, out);  // the 3-joint arm
  else
    riccatiRecursion<Eigen::Dynamic, Eigen::Dynamic>(A, B, Q, R, out);
  return out;
}

namespace {

// A_k, B_k and the hold defect of the periods of chunk c (kTvlqrPeriodsPerChunk of them) on `map`,
// from a fresh step proposal: what makes the chunk's numbers independent of the map's history.
void mapChunk(PeriodMap& map, int c, Tvlqr& g, Eigen::VectorXd& x_next) {
  const int N = static_cast<int>(g.A.size());
  const int k0 = c * kTvlqrPeriodsPerChunk, k1 = std::min(N, k0 + kTvlqrPeriodsPerChunk);
  map.resetStepProposal();
  for (int k = k0; k < k1; ++k) {
    const auto kk = static_cast<std::size_t>(k);
    map.jacobians(g.x_ref.col(k), g.u_ff.col(k), g.period, x_next, g.A[kk], g.B[kk]);
    g.hold_defect(k) = (x_next - g.x_ref.col(k + 1)).cwiseAbs().maxCoeff();
  }
}

// Every period's map, the chunks shared out among the maps in `maps`, one worker each (each slot
// written by one worker only; a failure is that of the first failing chunk, whatever the count).
void mapAllPeriods(std::vector<std::unique_ptr<PeriodMap>>& maps, Tvlqr& g) {
  const int N = static_cast<int>(g.A.size()), nx = static_cast<int>(g.x_ref.rows());
  const int chunks = (N + kTvlqrPeriodsPerChunk - 1) / kTvlqrPeriodsPerChunk;
  std::vector<Eigen::VectorXd> x_next(maps.size(), Eigen::VectorXd(nx));
  forEachTask(chunks, static_cast<int>(maps.size()), [&](int c, int worker) {
    const auto w = static_cast<std::size_t>(worker);
    mapChunk(*maps[w], c, g, x_next[w]);
  });
}

// Threads for the design's chunks: `requested` (0: all cores), at most one per chunk.
int designThreads(int requested, int periods) {
  return workerCount(requested, std::max(1, (periods + kTvlqrPeriodsPerChunk - 1) / kTvlqrPeriodsPerChunk),
                     "designTvlqr");
}

// The design along `reference` with the period maps of `maps` (one per thread; sizes checked by
// the callers).
Tvlqr designAlong(std::vector<std::unique_ptr<PeriodMap>>& maps, const TrackingReference& reference,
                  const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                  const Eigen::Ref<const Eigen::MatrixXd>& Qf) {
  const auto start = std::chrono::steady_clock::now();
  const int nx = reference.nx(), nu = reference.nu(), N = reference.ticks();
  requireWeights(Q, R, Qf, nx, nu, "designTvlqr");
  Tvlqr g;
  g.period = reference.period();
  g.t.resize(N + 1);
  for (int k = 0; k <= N; ++k) g.t(k) = reference.tickTime(k);
  g.x_ref = reference.states();
  g.u_ff = reference.feedForward();
  g.A.assign(static_cast<std::size_t>(N), Eigen::MatrixXd(nx, nx));
  g.B.assign(static_cast<std::size_t>(N), Eigen::MatrixXd(nx, nu));
  g.hold_defect.resize(N);
  mapAllPeriods(maps, g);
  FiniteHorizonLqr lqr = finiteHorizonDiscreteLqr(g.A, g.B, Q, R, Qf);
  g.K = std::move(lqr.K);
  g.S = std::move(lqr.S);
  g.Q = Q;
  g.R = R;
  g.Qf = g.S.back();
  for (const auto& map : maps) g.integrator_evaluations += map->stats().evaluations;
  g.design_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return g;
}

}  // namespace

Tvlqr designTvlqr(const optimal_control::ContinuousDynamics& dynamics, const TrackingReference& reference,
                  const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
                  const Eigen::Ref<const Eigen::MatrixXd>& Qf, const PeriodMapOptions& options) {
  if (dynamics.nx() != reference.nx() || dynamics.nu() != reference.nu())
    throw std::invalid_argument("designTvlqr: the dynamics and the reference differ in size");
  std::vector<std::unique_ptr<PeriodMap>> maps;
  maps.push_back(std::make_unique<PeriodMap>(dynamics, options));
  return designAlong(maps, reference, Q, R, Qf);
}

Tvlqr designTvlqr(const TrackingReference& reference, const TvlqrOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  const std::shared_ptr<const dynamics::Model> model = reference.model();
  if (!model)
    throw std::invalid_argument(
        "designTvlqr: the reference has no arm model (build it with armReference, or call the generic designTvlqr "
        "with the system's dynamics and a terminal weight)");
  const int n = model->nq();
  const Eigen::MatrixXd Q = options.Q.size() ? options.Q : defaultTrackingQ(n);
  const Eigen::MatrixXd R = options.R.size() ? options.R : defaultTrackingR(n);
  EquilibriumLqrOptions hold_options;
  hold_options.dare = options.dare;
  hold_options.u_equilibrium = reference.holdTorque();
  // The hold: the discrete LQR at the final pose (at rest: armReference checked it).
  EquilibriumLqr hold =
      discreteTimeLinearQuadraticRegulator(*model, reference.finalState(), reference.period(), Q, R, hold_options);
  if (model->nq() != reference.nu() || 2 * model->nq() != reference.nx())
    throw std::invalid_argument("designTvlqr: the reference's model and its states differ in size");
  // The planning model's maps (its fused exact right-hand side), one per thread.
  std::vector<std::unique_ptr<PeriodMap>> maps;
  const int threads = designThreads(options.threads, reference.ticks());
  for (int t = 0; t < threads; ++t) maps.push_back(std::make_unique<PeriodMap>(*model, options.period_map));
  Tvlqr g = designAlong(maps, reference, Q, R, options.Qf ? *options.Qf : hold.S);
  g.hold = std::move(hold);
  g.design_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return g;
}

std::vector<std::string> tvlqrGainColumns(const Tvlqr& g) {
  const int nx = static_cast<int>(g.x_ref.rows()), nu = static_cast<int>(g.u_ff.rows()), nq = nx / 2;
  // Built by appending (GCC 12 warns falsely, -Wrestrict, on "literal" + std::to_string(i)).
  const auto name = [](const char* prefix, int i, const char* suffix, int j = 0) {
    std::string s(prefix);
    s += std::to_string(i);
    s += suffix;
    if (j > 0) s += std::to_string(j);
    return s;
  };
  std::vector<std::string> c{"t"};
  for (int i = 1; i <= nq; ++i) c.push_back(name("q", i, "_ref"));
  for (int i = 1; i <= nx - nq; ++i) c.push_back(name("qd", i, "_ref"));
  for (int i = 1; i <= nu; ++i) c.push_back(name("u", i, "_ff"));
  for (int i = 1; i <= nu; ++i)
    for (int j = 1; j <= nx; ++j) c.push_back(name("K", i, "_", j));
  for (int i = 1; i <= nx; ++i)
    for (int j = 1; j <= nx; ++j) c.push_back(name("S", i, "_", j));
  return c;
}

Eigen::MatrixXd tvlqrGainTable(const Tvlqr& g) {
  const int nx = static_cast<int>(g.x_ref.rows()), nu = static_cast<int>(g.u_ff.rows()), N = g.ticks();
  Eigen::MatrixXd table(N + 1, 1 + nx + nu + nu * nx + nx * nx);
  const bool has_hold = g.hold.K.size() > 0;
  for (int k = 0; k <= N; ++k) {
    const Eigen::MatrixXd& K = k < N ? g.K[static_cast<std::size_t>(k)]
                                     : (has_hold ? g.hold.K : Eigen::MatrixXd(Eigen::MatrixXd::Zero(nu, nx)));
    const Eigen::VectorXd u = k < N ? Eigen::VectorXd(g.u_ff.col(k))
                                    : (has_hold ? g.hold.u_equilibrium : Eigen::VectorXd(Eigen::VectorXd::Zero(nu)));
    const Eigen::MatrixXd Kt = K.transpose(), St = g.S[static_cast<std::size_t>(k)].transpose();
    table(k, 0) = g.t(k);
    table.row(k).segment(1, nx) = g.x_ref.col(k).transpose();
    table.row(k).segment(1 + nx, nu) = u.transpose();
    table.row(k).segment(1 + nx + nu, nu * nx) = Eigen::Map<const Eigen::RowVectorXd>(Kt.data(), nu * nx);
    table.row(k).segment(1 + nx + nu + nu * nx, nx * nx) = Eigen::Map<const Eigen::RowVectorXd>(St.data(), nx * nx);
  }
  return table;
}

void writeTvlqrGainsCsv(const std::string& path, const Tvlqr& gains) {
  core::writeCsv(path, tvlqrGainColumns(gains), tvlqrGainTable(gains));
}

nlohmann::json tvlqrGainsJson(const Tvlqr& g) {
  nlohmann::json j;
  j["format"] = "armopt tvlqr 1";
  j["period"] = g.period;
  j["t"] = core::jsonArray(g.t);
  j["x_ref"] = rows(g.x_ref.transpose());
  j["u_ff"] = rows(g.u_ff.transpose());
  nlohmann::json K = nlohmann::json::array(), S = nlohmann::json::array();
  for (const Eigen::MatrixXd& k : g.K) K.push_back(rows(k));
  for (const Eigen::MatrixXd& s : g.S) S.push_back(rows(s));
  j["K"] = std::move(K);
  j["S"] = std::move(S);
  j["Q"] = rows(g.Q);
  j["R"] = rows(g.R);
  j["Qf"] = rows(g.Qf);
  if (g.hold.K.size() > 0)
    j["hold"] = {{"x", core::jsonArray(g.hold.x_equilibrium)},
                 {"u", core::jsonArray(g.hold.u_equilibrium)},
                 {"K", rows(g.hold.K)},
                 {"S", rows(g.hold.S)}};
  else
    j["hold"] = nullptr;
  return j;
}

void writeTvlqrGainsJson(const std::string& path, const Tvlqr& gains) {
  core::writeFileAtomically(path, tvlqrGainsJson(gains).dump(1) + "\n");
}

}  // namespace armopt::control
