#include "armopt/optimal_control/nlopt_solver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlopt.hpp>

#include "solution.hpp"

namespace armopt::optimal_control {
namespace {

// The transcription's NLP over its free variables (those with lower < upper): equalities
// g_i - lo_i = 0, inequalities g_i - hi_i <= 0 and lo_i - g_i <= 0 for the finite sides.
class ReducedNlp {
 public:
  ReducedNlp(const Transcription& tr, const Eigen::VectorXd& z0) : tr_(tr) {
    const int n = tr.numVariables(), m = tr.numConstraints();
    Eigen::VectorXd zl(n), zu(n), gl(m), gu(m);
    tr.variableBounds(zl, zu);
    tr.constraintBounds(gl, gu);
    full_ = z0.cwiseMax(zl).cwiseMin(zu);
    column_.assign(static_cast<std::size_t>(n), -1);
    for (int i = 0; i < n; ++i)
      if (zl(i) < zu(i)) {
        column_[static_cast<std::size_t>(i)] = static_cast<int>(free_.size());
        free_.push_back(i);
        lower_.push_back(zl(i));
        upper_.push_back(zu(i));
      }
    for (int i = 0; i < m; ++i) {
      if (gl(i) == gu(i)) {
        eq_.push_back({i, 1.0, gl(i)});
        continue;
      }
      if (std::isfinite(gu(i))) ineq_.push_back({i, 1.0, gu(i)});
      if (std::isfinite(gl(i))) ineq_.push_back({i, -1.0, gl(i)});
    }
  }

  unsigned dimension() const { return static_cast<unsigned>(free_.size()); }
  const std::vector<double>& lower() const { return lower_; }
  const std::vector<double>& upper() const { return upper_; }
  bool has_equalities() const { return !eq_.empty(); }
  bool has_inequalities() const { return !ineq_.empty(); }
  std::size_t equalities() const { return eq_.size(); }
  std::size_t inequalities() const { return ineq_.size(); }

  std::vector<double> reduce(const Eigen::VectorXd& z) const {
    std::vector<double> x(free_.size());
    for (std::size_t i = 0; i < free_.size(); ++i) x[i] = z(free_[i]);
    return x;
  }
  const Eigen::VectorXd& expand(const double* x) {
    for (std::size_t i = 0; i < free_.size(); ++i) full_(free_[i]) = x[i];
    return full_;
  }

  double objective(unsigned n, const double* x, double* grad) {
    const Timer timer(function_seconds);
    ++evaluations;
    double f = 0.0;
    guarded([&] {
      const Eigen::VectorXd& z = expand(x);
      if (grad) {
        Eigen::VectorXd g(tr_.numVariables());
        tr_.costGradient(z, g);
        for (unsigned i = 0; i < n; ++i) grad[i] = g(free_[i]);
      }
      f = tr_.cost(z);
    });
    return f;
  }

  // result[r] = sign (g_row - bound) for the rows of `set`; grad row-major (rows x n).
  struct Row {
    int row;
    double sign;
    double bound;
  };
  void rows(const std::vector<Row>& set, unsigned n, double* result, const double* x, double* grad) {
    const Timer timer(function_seconds);
    guarded([&] { rowValues(set, n, result, x, grad); });
  }
  void rowValues(const std::vector<Row>& set, unsigned n, double* result, const double* x, double* grad) {
    const Eigen::VectorXd& z = expand(x);
    Eigen::VectorXd g(tr_.numConstraints());
    tr_.constraints(z, g);
    for (std::size_t r = 0; r < set.size(); ++r) result[r] = set[r].sign * (g(set[r].row) - set[r].bound);
    if (!grad) return;
    // Dense Jacobian of the free columns (small problems only), then the selected rows.
    Eigen::VectorXd v(static_cast<Eigen::Index>(tr_.jacobianRows().size()));
    tr_.jacobianValues(z, v);
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(tr_.numConstraints(), n);
    for (std::size_t e = 0; e < tr_.jacobianRows().size(); ++e) {
      const int c = column_[static_cast<std::size_t>(tr_.jacobianCols()[e])];
      if (c >= 0) J(tr_.jacobianRows()[e], c) += v(static_cast<Eigen::Index>(e));
    }
    for (std::size_t r = 0; r < set.size(); ++r)
      for (unsigned c = 0; c < n; ++c) grad[r * n + c] = set[r].sign * J(set[r].row, c);
  }

  static double objective_cb(unsigned n, const double* x, double* grad, void* self) {
    return static_cast<ReducedNlp*>(self)->objective(n, x, grad);
  }
  static void eq_cb(unsigned /*m*/, double* result, unsigned n, const double* x, double* grad, void* self) {
    auto* p = static_cast<ReducedNlp*>(self);
    p->rows(p->eq_, n, result, x, grad);
  }
  static void ineq_cb(unsigned /*m*/, double* result, unsigned n, const double* x, double* grad, void* self) {
    auto* p = static_cast<ReducedNlp*>(self);
    p->rows(p->ineq_, n, result, x, grad);
  }

  int evaluations = 0;
  double function_seconds = 0.0;  // wall time inside the callbacks
  std::string error;              // what the first failed evaluation threw

 private:
  // NLopt has no failed-evaluation return and cannot back off: a callback that throws ends the
  // run. nlopt.hpp's wrappers would catch the exception but keep only its type ("nlopt
  // failure"), so its message is kept here and NLopt is stopped by its own forced_stop; every
  // later call (AUGLAG evaluates on after a forced stop) stops again without evaluating.
  template <class F>
  void guarded(F&& f) {
    if (!error.empty()) throw nlopt::forced_stop();
    try {
      f();
    } catch (const std::exception& e) {
      error = e.what();
      if (error.empty()) error = "an exception without a message";
      throw nlopt::forced_stop();
    }
  }

  // Adds the lifetime of the scope to `total`.
  struct Timer {
    double& total;
    std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
    explicit Timer(double& t) : total(t) {}
    ~Timer() { total += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); }
  };

  const Transcription& tr_;
  Eigen::VectorXd full_;
  std::vector<int> free_;
  std::vector<int> column_;  // full index -> free index, or -1 when fixed
  std::vector<double> lower_, upper_;
  std::vector<Row> eq_, ineq_;
};

}  // namespace

Result solveNlopt(const Transcription& tr, const Eigen::VectorXd& z0, const NloptOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  if (z0.size() != tr.numVariables())
    throw std::invalid_argument("solveNlopt: z0 has " + std::to_string(z0.size()) + " entries, expected " +
                                std::to_string(tr.numVariables()));
  ReducedNlp nlp(tr, z0);
  const unsigned n = nlp.dimension();
  if (options.algorithm == "LD_SLSQP" && n > static_cast<unsigned>(options.max_slsqp_variables))
    throw std::invalid_argument(
        "solveNlopt: LD_SLSQP on " + std::to_string(n) + " free variables, above its cap of " +
        std::to_string(options.max_slsqp_variables) +
        " (dense O(n^3) subproblems that NLopt's maxtime cannot interrupt): use fewer transcription.intervals, "
        "solver.algorithm \"AUGLAG\", or solver \"ipopt\"");

  nlopt::opt opt;
  Result r;
  if (options.algorithm == "LD_SLSQP") {
    opt = nlopt::opt(nlopt::LD_SLSQP, n);
    r.solver = "nlopt LD_SLSQP";
  } else if (options.algorithm == "AUGLAG") {
    opt = nlopt::opt(nlopt::AUGLAG, n);
    nlopt::opt local(nlopt::LD_LBFGS, n);
    local.set_ftol_rel(options.ftol_rel);
    local.set_xtol_rel(options.xtol_rel);
    local.set_maxeval(options.max_eval);
    opt.set_local_optimizer(local);
    r.solver = "nlopt AUGLAG+LD_LBFGS";
  } else {
    throw std::invalid_argument("solveNlopt: algorithm must be \"LD_SLSQP\" or \"AUGLAG\", got \"" +
                                options.algorithm + "\"");
  }
  opt.set_lower_bounds(nlp.lower());
  opt.set_upper_bounds(nlp.upper());
  opt.set_min_objective(&ReducedNlp::objective_cb, &nlp);
  if (nlp.has_equalities())
    opt.add_equality_mconstraint(&ReducedNlp::eq_cb, &nlp, std::vector<double>(nlp.equalities(), options.constraint_tol));
  if (nlp.has_inequalities())
    opt.add_inequality_mconstraint(&ReducedNlp::ineq_cb, &nlp,
                                   std::vector<double>(nlp.inequalities(), options.constraint_tol));
  opt.set_ftol_rel(options.ftol_rel);
  opt.set_xtol_rel(options.xtol_rel);
  opt.set_maxeval(options.max_eval);
  opt.set_maxtime(options.max_seconds);

  std::vector<double> x = nlp.reduce(z0);
  for (unsigned i = 0; i < n; ++i) x[i] = std::clamp(x[i], nlp.lower()[i], nlp.upper()[i]);
  double f = 0.0;
  nlopt_result code = NLOPT_FAILURE;
  const auto t_opt = std::chrono::steady_clock::now();
  try {
    code = static_cast<nlopt_result>(opt.optimize(x, f));
  } catch (const nlopt::roundoff_limited&) {
    code = NLOPT_ROUNDOFF_LIMITED;
  } catch (const nlopt::forced_stop&) {
    code = NLOPT_FORCED_STOP;
  } catch (const std::bad_alloc&) {
    code = NLOPT_OUT_OF_MEMORY;
  } catch (const std::invalid_argument& e) {
    code = NLOPT_INVALID_ARGS;
    r.detail = e.what();
  } catch (const std::runtime_error& e) {
    code = NLOPT_FAILURE;
    r.detail = e.what();
  }
  r.function_seconds = nlp.function_seconds;
  r.solver_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_opt).count() - r.function_seconds;
  if (!nlp.error.empty()) code = NLOPT_FORCED_STOP;  // whatever NLopt made of the stop
  r.status = nlopt_result_to_string(code);
  r.z = nlp.expand(x.data());
  r.iterations = nlp.evaluations;
  r.hessian = "none";
  if (!nlp.error.empty()) {
    // NLopt's x after a forced stop is its best point so far, which may be the failing one.
    r.iterate = "last iterate";
    r.detail = "stopped: an evaluation failed (" + nlp.error + "); NLopt cannot back off from it";
    try {
      detail::complete(tr, r);
    } catch (const std::exception&) {
      r.z = z0;
      r.iterate = "none";
      detail::complete(tr, r);
    }
  } else {
    detail::complete(tr, r);
  }
  // ROUNDOFF_LIMITED is NLopt's "halted because roundoff errors limited progress": the point may
  // be anywhere near the optimum, so it is not counted as converged even when it is feasible.
  const bool converged = code == NLOPT_SUCCESS || code == NLOPT_STOPVAL_REACHED || code == NLOPT_FTOL_REACHED ||
                         code == NLOPT_XTOL_REACHED;
  r.success = converged && r.max_violation <= options.feasibility_tol;
  if (r.detail.empty()) {
    if (code == NLOPT_ROUNDOFF_LIMITED)
      r.detail = "round-off limited progress: not a converged point";
    else if (converged && !r.success)
      r.detail = "stopped at an infeasible point";
  }
  r.solve_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

}  // namespace armopt::optimal_control
