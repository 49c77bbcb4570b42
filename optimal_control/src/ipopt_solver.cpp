#include "armopt/optimal_control/ipopt_solver.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdarg>
#include <cstdlib>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>

#include <IpIpoptApplication.hpp>
#include <IpIpoptData.hpp>
#include <IpJournalist.hpp>
#include <IpRegOptions.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>

#include "solution.hpp"

namespace armopt::optimal_control {
namespace {

using Ipopt::Index;
using Ipopt::Number;

const char* status_name(Ipopt::ApplicationReturnStatus s) {
  switch (s) {
    case Ipopt::Solve_Succeeded: return "Solve_Succeeded";
    case Ipopt::Solved_To_Acceptable_Level: return "Solved_To_Acceptable_Level";
    case Ipopt::Infeasible_Problem_Detected: return "Infeasible_Problem_Detected";
    case Ipopt::Search_Direction_Becomes_Too_Small: return "Search_Direction_Becomes_Too_Small";
    case Ipopt::Diverging_Iterates: return "Diverging_Iterates";
    case Ipopt::User_Requested_Stop: return "User_Requested_Stop";
    case Ipopt::Feasible_Point_Found: return "Feasible_Point_Found";
    case Ipopt::Maximum_Iterations_Exceeded: return "Maximum_Iterations_Exceeded";
    case Ipopt::Restoration_Failed: return "Restoration_Failed";
    case Ipopt::Error_In_Step_Computation: return "Error_In_Step_Computation";
    case Ipopt::Maximum_CpuTime_Exceeded: return "Maximum_CpuTime_Exceeded";
    case Ipopt::Not_Enough_Degrees_Of_Freedom: return "Not_Enough_Degrees_Of_Freedom";
    case Ipopt::Invalid_Problem_Definition: return "Invalid_Problem_Definition";
    case Ipopt::Invalid_Option: return "Invalid_Option";
    case Ipopt::Invalid_Number_Detected: return "Invalid_Number_Detected";
    case Ipopt::Unrecoverable_Exception: return "Unrecoverable_Exception";
    case Ipopt::NonIpopt_Exception_Thrown: return "NonIpopt_Exception_Thrown";
    case Ipopt::Insufficient_Memory: return "Insufficient_Memory";
    case Ipopt::Internal_Error: return "Internal_Error";
  }
  return "Unknown_Status";
}

const char* solver_return_name(Ipopt::SolverReturn s) {
  switch (s) {
    case Ipopt::SUCCESS: return "SUCCESS";
    case Ipopt::MAXITER_EXCEEDED: return "MAXITER_EXCEEDED";
    case Ipopt::CPUTIME_EXCEEDED: return "CPUTIME_EXCEEDED";
    case Ipopt::STOP_AT_TINY_STEP: return "STOP_AT_TINY_STEP";
    case Ipopt::STOP_AT_ACCEPTABLE_POINT: return "STOP_AT_ACCEPTABLE_POINT";
    case Ipopt::LOCAL_INFEASIBILITY: return "LOCAL_INFEASIBILITY";
    case Ipopt::USER_REQUESTED_STOP: return "USER_REQUESTED_STOP";
    case Ipopt::FEASIBLE_POINT_FOUND: return "FEASIBLE_POINT_FOUND";
    case Ipopt::DIVERGING_ITERATES: return "DIVERGING_ITERATES";
    case Ipopt::RESTORATION_FAILURE: return "RESTORATION_FAILURE";
    case Ipopt::ERROR_IN_STEP_COMPUTATION: return "ERROR_IN_STEP_COMPUTATION";
    case Ipopt::INVALID_NUMBER_DETECTED: return "INVALID_NUMBER_DETECTED";
    case Ipopt::TOO_FEW_DEGREES_OF_FREEDOM: return "TOO_FEW_DEGREES_OF_FREEDOM";
    case Ipopt::INVALID_OPTION: return "INVALID_OPTION";
    case Ipopt::OUT_OF_MEMORY: return "OUT_OF_MEMORY";
    case Ipopt::INTERNAL_ERROR: return "INTERNAL_ERROR";
    case Ipopt::UNASSIGNED: return "UNASSIGNED";
  }
  return "UNKNOWN";
}

// Ipopt treats |bound| >= 1e19 (nlp_*_bound_inf) as no bound.
double ipopt_bound(double b) { return std::clamp(b, -1e20, 1e20); }

using ConstMap = Eigen::Map<const Eigen::VectorXd>;
using Map = Eigen::Map<Eigen::VectorXd>;

using Clock = std::chrono::steady_clock;

class TranscriptionNlp : public Ipopt::TNLP {
 public:
  TranscriptionNlp(const Transcription& tr, const Eigen::VectorXd& z0, const Duals* duals, Eigen::VectorXd g_scaling,
                   HessianMode hessian)
      : tr_(tr), z0_(z0), duals_(duals), g_scaling_(std::move(g_scaling)), hessian_(hessian) {}

  // The next start of a session (IpoptSession): its point and multipliers, the outcome cleared.
  void restart(const Eigen::VectorXd& z0, const Duals* duals) {
    z0_ = z0;
    duals_ = duals;
    finalized = have_iterate = false;
    solver_return = Ipopt::UNASSIGNED;
    error.clear();
    last_x_.resize(0);
  }

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac_g, Index& nnz_h_lag, IndexStyleEnum& index_style) override {
    n = tr_.numVariables();
    m = tr_.numConstraints();
    nnz_jac_g = static_cast<Index>(tr_.jacobianRows().size());
    nnz_h_lag = hessian_ != HessianMode::LimitedMemory ? static_cast<Index>(tr_.hessianRows().size()) : 0;
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* x_l, Number* x_u, Index m, Number* g_l, Number* g_u) override {
    Map zl(x_l, n), zu(x_u, n), gl(g_l, m), gu(g_u, m);
    tr_.variableBounds(zl, zu);
    tr_.constraintBounds(gl, gu);
    zl = zl.unaryExpr(&ipopt_bound);
    zu = zu.unaryExpr(&ipopt_bound);
    gl = gl.unaryExpr(&ipopt_bound);
    gu = gu.unaryExpr(&ipopt_bound);
    return true;
  }

  bool get_scaling_parameters(Number& obj_scaling, bool& use_x_scaling, Index /*n*/, Number* /*x_scaling*/,
                              bool& use_g_scaling, Index m, Number* g_scaling) override {
    obj_scaling = 1.0;
    use_x_scaling = false;
    use_g_scaling = g_scaling_.size() == m;
    if (use_g_scaling) Map(g_scaling, m) = g_scaling_;
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* z_L, Number* z_U, Index m,
                          bool init_lambda, Number* lambda) override {
    // Ipopt asks for multipliers only with warm_start_init_point, which solveIpopt sets only
    // when it has them.
    if ((init_z || init_lambda) && duals_ == nullptr) return false;
    if (init_x) Map(x, n) = z0_;
    if (init_z) {
      Map(z_L, n) = duals_->z_lower;
      Map(z_U, n) = duals_->z_upper;
    }
    if (init_lambda) Map(lambda, m) = duals_->lambda;
    return true;
  }

  bool eval_f(Index n, const Number* x, bool new_x, Number& obj_value) override {
    if (new_x) last_x_ = ConstMap(x, n);
    return guarded([&] { obj_value = tr_.cost(ConstMap(x, n)); });
  }

  bool eval_grad_f(Index n, const Number* x, bool /*new_x*/, Number* grad_f) override {
    return guarded([&] { tr_.costGradient(ConstMap(x, n), Map(grad_f, n)); });
  }

  bool eval_g(Index n, const Number* x, bool new_x, Index m, Number* g) override {
    if (new_x) last_x_ = ConstMap(x, n);
    return guarded([&] { tr_.constraints(ConstMap(x, n), Map(g, m)); });
  }

  // Called once per accepted iterate; the point evaluated last is the one just accepted (the line
  // search evaluates the trial point it accepts last). Kept for a stop without finalize_solution.
  bool intermediate_callback(Ipopt::AlgorithmMode /*mode*/, Index /*iter*/, Number /*obj_value*/, Number /*inf_pr*/,
                             Number /*inf_du*/, Number /*mu*/, Number /*d_norm*/, Number /*regularization_size*/,
                             Number /*alpha_du*/, Number /*alpha_pr*/, Index /*ls_trials*/,
                             const Ipopt::IpoptData* /*ip_data*/,
                             Ipopt::IpoptCalculatedQuantities* /*ip_cq*/) override {
    if (last_x_.size() > 0) {
      iterate = last_x_;
      have_iterate = true;
    }
    return Clock::now() < deadline;  // false: User_Requested_Stop
  }

  bool eval_jac_g(Index n, const Number* x, bool /*new_x*/, Index /*m*/, Index nele_jac, Index* iRow, Index* jCol,
                  Number* values) override {
    if (values == nullptr) {
      std::copy(tr_.jacobianRows().begin(), tr_.jacobianRows().end(), iRow);
      std::copy(tr_.jacobianCols().begin(), tr_.jacobianCols().end(), jCol);
      return true;
    }
    return guarded([&] { tr_.jacobianValues(ConstMap(x, n), Map(values, nele_jac)); });
  }

  bool eval_h(Index n, const Number* x, bool /*new_x*/, Number obj_factor, Index m, const Number* lambda,
              bool /*new_lambda*/, Index nele_hess, Index* iRow, Index* jCol, Number* values) override {
    if (hessian_ == HessianMode::LimitedMemory) return false;
    if (values == nullptr) {
      std::copy(tr_.hessianRows().begin(), tr_.hessianRows().end(), iRow);
      std::copy(tr_.hessianCols().begin(), tr_.hessianCols().end(), jCol);
      return true;
    }
    return guarded(
        [&] { tr_.hessianValues(ConstMap(x, n), obj_factor, ConstMap(lambda, m), Map(values, nele_hess),
                                hessian_ == HessianMode::Exact); });
  }

  void finalize_solution(Ipopt::SolverReturn status, Index n, const Number* x, const Number* z_L, const Number* z_U,
                         Index m, const Number* /*g*/, const Number* lambda, Number /*obj_value*/,
                         const Ipopt::IpoptData* ip_data, Ipopt::IpoptCalculatedQuantities* /*ip_cq*/) override {
    finalized = true;
    if (ip_data != nullptr) barrier = ip_data->curr_mu();
    solver_return = status;
    z = ConstMap(x, n);
    z_lower = ConstMap(z_L, n);
    z_upper = ConstMap(z_U, n);
    lambda_ = ConstMap(lambda, m);
  }

  bool finalized = false;
  bool have_iterate = false;
  Clock::time_point deadline = Clock::time_point::max();  // IpoptOptions::wall_time_limit
  Eigen::VectorXd iterate;  // the last accepted iterate (intermediate_callback)
  Ipopt::SolverReturn solver_return = Ipopt::UNASSIGNED;
  Eigen::VectorXd z, z_lower, z_upper, lambda_;
  double barrier = std::numeric_limits<double>::quiet_NaN();
  double function_seconds = 0.0;  // wall time inside the eval_* callbacks
  std::string error;              // first exception thrown by a callback

 private:
  // Runs one callback: its time goes to function_seconds, an exception to `error` (Ipopt then
  // sees a failed evaluation and backtracks or stops) instead of unwinding through Fortran.
  template <class F>
  bool guarded(F&& f) {
    const auto t0 = Clock::now();
    bool ok = true;
    try {
      f();
    } catch (const std::exception& e) {
      if (error.empty()) error = e.what();
      ok = false;
    }
    function_seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    return ok;
  }

  const Transcription& tr_;
  Eigen::VectorXd last_x_;  // the point of the latest evaluation with new_x
  Eigen::VectorXd z0_;
  const Duals* duals_;
  Eigen::VectorXd g_scaling_;
  HessianMode hessian_;
};


// Sets an option given as text with the type Ipopt registered for it. Ipopt's own refusal goes to
// its journal (stdout), so the checks are made here and the message names the key.
void setTextOption(Ipopt::IpoptApplication& app, const std::string& key, const std::string& value) {
  const Ipopt::SmartPtr<const Ipopt::RegisteredOption> option = app.RegOptions()->GetOption(key);
  if (!Ipopt::IsValid(option))
    throw std::invalid_argument("Ipopt option " + key + ": no such option (see Ipopt's documentation for the names)");
  const Ipopt::SmartPtr<Ipopt::OptionsList> list = app.Options();
  char* end = nullptr;
  switch (option->Type()) {
    case Ipopt::OT_Number: {
      const double v = std::strtod(value.c_str(), &end);
      if (value.empty() || *end != '\0' || !std::isfinite(v))
        throw std::invalid_argument("Ipopt option " + key + "=" + value + ": expected a number");
      if (!option->IsValidNumberSetting(v))
        throw std::invalid_argument("Ipopt option " + key + "=" + value + ": out of its range (" +
                                    option->ShortDescription() + ")");
      if (!list->SetNumericValue(key, v)) throw std::invalid_argument("Ipopt option " + key + "=" + value + ": refused");
      return;
    }
    case Ipopt::OT_Integer: {
      errno = 0;
      const long v = std::strtol(value.c_str(), &end, 10);
      if (value.empty() || *end != '\0' || errno == ERANGE || v < std::numeric_limits<Ipopt::Index>::min() ||
          v > std::numeric_limits<Ipopt::Index>::max())
        throw std::invalid_argument("Ipopt option " + key + "=" + value + ": expected an integer");
      if (!option->IsValidIntegerSetting(static_cast<Ipopt::Index>(v)))
        throw std::invalid_argument("Ipopt option " + key + "=" + value + ": out of its range (" +
                                    option->ShortDescription() + ")");
      if (!list->SetIntegerValue(key, static_cast<Ipopt::Index>(v)))
        throw std::invalid_argument("Ipopt option " + key + "=" + value + ": refused");
      return;
    }
    case Ipopt::OT_String:
      if (!option->IsValidStringSetting(value))
        throw std::invalid_argument("Ipopt option " + key + "=" + value + ": not one of its values");
      if (!list->SetStringValue(key, value)) throw std::invalid_argument("Ipopt option " + key + "=" + value + ": refused");
      return;
    default:
      throw std::invalid_argument("Ipopt option " + key + ": of unknown type");
  }
}

void checkStart(const Transcription& tr, const Eigen::VectorXd& z0, const Duals* duals) {
  if (z0.size() != tr.numVariables())
    throw std::invalid_argument("solveIpopt: z0 has " + std::to_string(z0.size()) + " entries, expected " +
                                std::to_string(tr.numVariables()));
  if (duals) {
    const Eigen::Index n = tr.numVariables(), m = tr.numConstraints();
    if (duals->lambda.size() != m || duals->z_lower.size() != n || duals->z_upper.size() != n)
      throw std::invalid_argument("solveIpopt: the multipliers (" + std::to_string(duals->lambda.size()) + " lambda, " +
                                  std::to_string(duals->z_lower.size()) + " z_lower, " +
                                  std::to_string(duals->z_upper.size()) + " z_upper) do not fit this NLP (" +
                                  std::to_string(m) + " constraints, " + std::to_string(n) +
                                  " variables): they belong to another mesh or problem");
    if (!duals->lambda.allFinite() || !duals->z_lower.allFinite() || !duals->z_upper.allFinite() ||
        (duals->z_lower.array() < 0.0).any() || (duals->z_upper.array() < 0.0).any())
      throw std::invalid_argument("solveIpopt: the multipliers must be finite, and z_lower, z_upper >= 0");
  }
}

std::string scalingMethod(const IpoptOptions& options) {
  if (options.scaling == "defects") return "user-scaling";
  if (options.scaling == "gradient-based" || options.scaling == "none") return options.scaling;
  throw std::invalid_argument("solveIpopt: scaling must be \"defects\", \"gradient-based\" or \"none\", got \"" +
                              options.scaling + "\"");
}

// Every option of one solve. A session sets them again before each solve, so the warm-start ones
// are also switched off explicitly (Ipopt's defaults) for a start without multipliers.
void configure(Ipopt::IpoptApplication& app, const IpoptOptions& options, const Duals* duals, bool session) {
  Ipopt::SmartPtr<Ipopt::OptionsList> o = app.Options();
  bool ok = o->SetIntegerValue("print_level", options.print_level);
  if (options.print_level <= 0) ok = o->SetStringValue("sb", "yes") && ok;  // no banner
  ok = o->SetNumericValue("tol", options.tol) && ok;
  ok = o->SetIntegerValue("max_iter", options.max_iter) && ok;
  ok = o->SetStringValue("linear_solver", options.linear_solver) && ok;
  // Gauss-Newton is a Hessian of the transcription's own, given to Ipopt as "exact".
  ok = o->SetStringValue("hessian_approximation",
                         options.hessian == HessianMode::LimitedMemory ? "limited-memory" : "exact") && ok;
  ok = o->SetStringValue("nlp_scaling_method", scalingMethod(options)) && ok;
  ok = o->SetNumericValue("acceptable_tol", options.acceptable_tol) && ok;
  ok = o->SetNumericValue("acceptable_constr_viol_tol", options.acceptable_constr_viol_tol) && ok;
  ok = o->SetIntegerValue("acceptable_iter", options.acceptable_iter) && ok;
  if (duals) {
    const WarmStartOptions& w = options.warm_start;
    ok = o->SetStringValue("warm_start_init_point", "yes") && ok;
    for (const char* k : {"warm_start_bound_push", "warm_start_bound_frac", "warm_start_slack_bound_push",
                          "warm_start_slack_bound_frac"})
      ok = o->SetNumericValue(k, w.bound_push) && ok;
    ok = o->SetNumericValue("warm_start_mult_bound_push", w.mult_bound_push) && ok;
    // The barrier the earlier solve ended with (never below Ipopt's mu_min default 1e-11).
    const double mu = std::isfinite(duals->barrier) && duals->barrier > 0.0 ? std::max(duals->barrier, 1e-11) : w.mu_init;
    ok = o->SetNumericValue("mu_init", mu) && ok;
  } else if (session) {
    ok = o->SetStringValue("warm_start_init_point", "no") && ok;
    ok = o->SetNumericValue("mu_init", 0.1) && ok;
  }
  for (const auto& [k, v] : options.string_options) ok = o->SetStringValue(k, v) && ok;
  for (const auto& [k, v] : options.numeric_options) ok = o->SetNumericValue(k, v) && ok;
  for (const auto& [k, v] : options.integer_options) ok = o->SetIntegerValue(k, v) && ok;
  if (!ok) throw std::invalid_argument("solveIpopt: Ipopt refused one of armopt's own options (a bug: please report it)");
  for (const auto& [k, v] : options.text_options) setTextOption(app, k, v);
}

// Ipopt reports an option it refuses only once solving starts (a linear solver it was not built
// with, an output_file it cannot open), in its journal at the error level, which print_level 0
// silences. A journal of our own keeps the messages of exactly that level (not the banner, which
// is "insuppressible", below it) for the Result's detail.
class ErrorJournal : public Ipopt::StreamJournal {
 public:
  ErrorJournal() : Ipopt::StreamJournal("armopt_errors", Ipopt::J_ERROR) {}

 protected:
  void PrintImpl(Ipopt::EJournalCategory category, Ipopt::EJournalLevel level, const char* str) override {
    if (level == Ipopt::J_ERROR) Ipopt::StreamJournal::PrintImpl(category, level, str);
  }
  void PrintfImpl(Ipopt::EJournalCategory category, Ipopt::EJournalLevel level, const char* format,
                  va_list ap) override {
    if (level == Ipopt::J_ERROR) Ipopt::StreamJournal::PrintfImpl(category, level, format, ap);
  }
};

void captureErrors(Ipopt::IpoptApplication& app, std::ostringstream& sink) {
  Ipopt::SmartPtr<ErrorJournal> journal = new ErrorJournal();
  journal->SetOutputStream(&sink);
  app.Jnlst()->AddJournal(Ipopt::GetRawPtr(journal));
}

// The captured text on one line: Ipopt's "Exception message: ..." part when there is one, white
// space collapsed, at most 240 characters.
std::string errorText(const std::ostringstream& sink) {
  std::string text = sink.str();
  if (const auto p = text.find("Exception message:"); p != std::string::npos) text = text.substr(p + 18);
  std::string line;
  for (const char c : text) {
    const bool space = c == '\n' || c == '\r' || c == '\t' || c == ' ';
    if (space && (line.empty() || line.back() == ' ')) continue;
    line += space ? ' ' : c;
  }
  while (!line.empty() && line.back() == ' ') line.pop_back();
  if (line.size() > 240) line = line.substr(0, 237) + "...";
  return line;
}

void setDeadline(TranscriptionNlp& nlp, Clock::time_point start, const IpoptOptions& options) {
  nlp.deadline = Clock::time_point::max();
  if (std::isfinite(options.wall_time_limit))
    nlp.deadline = start + std::chrono::duration_cast<Clock::duration>(
                               std::chrono::duration<double>(std::max(options.wall_time_limit, 0.0)));
}

// The Result of a finished (or failed) solve.
Result collect(const Transcription& tr, Ipopt::IpoptApplication& app, const TranscriptionNlp& nlp,
               Ipopt::ApplicationReturnStatus status, const Eigen::VectorXd& z0, const IpoptOptions& options,
               Clock::time_point start, Clock::time_point t_opt, double function_seconds_before,
               const std::string& ipopt_error) {
  Result r;
  r.solver = "ipopt";
  r.function_seconds = nlp.function_seconds - function_seconds_before;
  r.solver_seconds = std::chrono::duration<double>(Clock::now() - t_opt).count() - r.function_seconds;
  r.status = status_name(status);
  r.detail = solver_return_name(nlp.solver_return);
  if (!nlp.error.empty()) r.detail += "; callback error: " + nlp.error;
  if (!ipopt_error.empty()) r.detail += "; Ipopt: " + ipopt_error;
  r.success = status == Ipopt::Solve_Succeeded || status == Ipopt::Solved_To_Acceptable_Level;
  r.acceptable = status == Ipopt::Solved_To_Acceptable_Level;
  if (Ipopt::IsValid(app.Statistics())) r.iterations = app.Statistics()->IterationCount();
  r.hessian = options.hessian == HessianMode::Exact ? detail::exactHessianNote(tr)
                                                     : std::string(hessianModeName(options.hessian));
  if (nlp.finalized) {
    r.z = nlp.z;
    r.lambda = nlp.lambda_;
    r.z_lower = nlp.z_lower;
    r.z_upper = nlp.z_upper;
    r.barrier = nlp.barrier;
  } else if (nlp.have_iterate) {
    r.z = nlp.iterate;
    r.iterate = "last iterate";
  } else {
    r.z = z0;
    r.iterate = "none";
  }
  detail::complete(tr, r);
  r.solve_seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return r;
}

Result solve(const Transcription& tr, const Eigen::VectorXd& z0, const Duals* duals, const IpoptOptions& options) {
  const auto start = Clock::now();
  checkStart(tr, z0, duals);
  std::ostringstream ipopt_errors;  // outlives the application, whose journal writes to it
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  captureErrors(*app, ipopt_errors);
  configure(*app, options, duals, false);
  Eigen::VectorXd scaling;
  if (options.scaling == "defects") scaling = tr.constraintScaling(z0);
  Ipopt::SmartPtr<TranscriptionNlp> nlp =
      new TranscriptionNlp(tr, z0, duals, scaling, options.hessian);
  // An empty file name: no ipopt.opt is read from the working directory.
  Ipopt::ApplicationReturnStatus status = app->Initialize("");
  const auto t_opt = Clock::now();
  setDeadline(*nlp, start, options);
  if (status == Ipopt::Solve_Succeeded) status = app->OptimizeTNLP(Ipopt::SmartPtr<Ipopt::TNLP>(Ipopt::GetRawPtr(nlp)));
  return collect(tr, *app, *nlp, status, z0, options, start, t_opt, 0.0, errorText(ipopt_errors));
}

}  // namespace

Result solveIpopt(const Transcription& tr, const Eigen::VectorXd& z0, const IpoptOptions& options) {
  return solve(tr, z0, nullptr, options);
}

Result solveIpopt(const Transcription& tr, const Eigen::VectorXd& z0, const Duals& duals, const IpoptOptions& options) {
  return solve(tr, z0, &duals, options);
}

struct IpoptSession::Impl {
  const Transcription& tr;
  IpoptOptions options;
  std::ostringstream ipopt_errors;  // before app: outlives it
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  Ipopt::SmartPtr<TranscriptionNlp> nlp;
  bool started = false;
  Impl(const Transcription& t, IpoptOptions o) : tr(t), options(std::move(o)) {}
};

IpoptSession::IpoptSession(const Transcription& transcription, IpoptOptions options)
    : impl_(std::make_unique<Impl>(transcription, std::move(options))) {
  scalingMethod(impl_->options);  // refuses a bad name now
}

IpoptSession::~IpoptSession() = default;

IpoptOptions& IpoptSession::options() { return impl_->options; }

Result IpoptSession::solve(const Eigen::VectorXd& z0, const Duals* duals) {
  Impl& s = *impl_;
  const auto start = Clock::now();
  checkStart(s.tr, z0, duals);
  s.ipopt_errors.str("");
  if (!s.started) {
    s.app = IpoptApplicationFactory();
    captureErrors(*s.app, s.ipopt_errors);
    configure(*s.app, s.options, duals, true);
    Eigen::VectorXd scaling;
    if (s.options.scaling == "defects") scaling = s.tr.constraintScaling(z0);
    s.nlp = new TranscriptionNlp(s.tr, z0, duals, scaling, s.options.hessian);
    const Ipopt::ApplicationReturnStatus init = s.app->Initialize("");
    if (init != Ipopt::Solve_Succeeded) {
      const auto t = Clock::now();
      return collect(s.tr, *s.app, *s.nlp, init, z0, s.options, start, t, 0.0, errorText(s.ipopt_errors));
    }
  } else {
    configure(*s.app, s.options, duals, true);
    s.nlp->restart(z0, duals);
  }
  const double before = s.nlp->function_seconds;
  const auto t_opt = Clock::now();
  setDeadline(*s.nlp, start, s.options);
  const Ipopt::SmartPtr<Ipopt::TNLP> tnlp(Ipopt::GetRawPtr(s.nlp));
  const Ipopt::ApplicationReturnStatus status = s.started ? s.app->ReOptimizeTNLP(tnlp) : s.app->OptimizeTNLP(tnlp);
  s.started = true;
  return collect(s.tr, *s.app, *s.nlp, status, z0, s.options, start, t_opt, before, errorText(s.ipopt_errors));
}

std::string_view hessianModeName(HessianMode mode) {
  switch (mode) {
    case HessianMode::Exact: return "exact";
    case HessianMode::LimitedMemory: return "limited-memory";
    case HessianMode::GaussNewton: return "gauss-newton";
  }
  return "?";
}

HessianMode hessianModeFromName(std::string_view name) {
  if (name == "exact") return HessianMode::Exact;
  if (name == "limited-memory") return HessianMode::LimitedMemory;
  throw std::invalid_argument("unknown Hessian mode \"" + std::string(name) + "\": expected \"exact\" or \"limited-memory\"");
}

}  // namespace armopt::optimal_control
