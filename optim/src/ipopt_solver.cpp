// Ipopt adapter: the Jacobian's structural nonzeros, the exchange over per-sample rows
// (exchange.hpp), limited-memory Hessian, a global lock so that no two Ipopt
// solves ever run at once in this process (Ipopt 3.11's sequential MUMPS is not thread-safe),
// no exception across a callback.
#include <IpIpoptApplication.hpp>
#include <IpTNLP.hpp>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>
#include <mutex>
#include <optional>
#include <stdexcept>

#include "cached_nlp.hpp"
#include "exchange.hpp"
#include "spm/optim/nlp.hpp"

namespace spm::optim {

namespace {

std::mutex& ipopt_mutex() {
  static std::mutex m;
  return m;
}

const char* status_name(Ipopt::ApplicationReturnStatus s) {
  using namespace Ipopt;
  switch (s) {
    case Solve_Succeeded:
      return "Solve_Succeeded";
    case Solved_To_Acceptable_Level:
      return "Solved_To_Acceptable_Level";
    case Infeasible_Problem_Detected:
      return "Infeasible_Problem_Detected";
    case Search_Direction_Becomes_Too_Small:
      return "Search_Direction_Becomes_Too_Small";
    case Diverging_Iterates:
      return "Diverging_Iterates";
    case User_Requested_Stop:
      return "User_Requested_Stop";
    case Feasible_Point_Found:
      return "Feasible_Point_Found";
    case Maximum_Iterations_Exceeded:
      return "Maximum_Iterations_Exceeded";
    case Restoration_Failed:
      return "Restoration_Failed";
    case Error_In_Step_Computation:
      return "Error_In_Step_Computation";
    case Maximum_CpuTime_Exceeded:
      return "Maximum_CpuTime_Exceeded";
    case Not_Enough_Degrees_Of_Freedom:
      return "Not_Enough_Degrees_Of_Freedom";
    case Invalid_Problem_Definition:
      return "Invalid_Problem_Definition";
    case Invalid_Option:
      return "Invalid_Option";
    case Invalid_Number_Detected:
      return "Invalid_Number_Detected";
    case Unrecoverable_Exception:
      return "Unrecoverable_Exception";
    case NonIpopt_Exception_Thrown:
      return "NonIpopt_Exception_Thrown";
    case Insufficient_Memory:
      return "Insufficient_Memory";
    case Internal_Error:
      return "Internal_Error";
  }
  return "Unknown_Status";
}

/// One solve's view of the problem: the rows `rows` of g (all of them, or the exchange's
/// active set) with their structural nonzeros, over the evaluation cache all rounds share.
class Adapter : public Ipopt::TNLP {
 public:
  Adapter(detail::CachedNlp& cache, const std::vector<int>& rows,
          const std::vector<std::vector<int>>& cols, const std::vector<double>& z0)
      : c(cache), rows_(rows), z0_(z0) {
    // Each nonzero keeps its row of this solve: a row without any (a scalarization row whose
    // coefficients are all 0) still takes its index.
    for (std::size_t i = 0; i < rows_.size(); ++i)
      for (int j : cols[static_cast<std::size_t>(rows_[i])])
        nz_.push_back({static_cast<Ipopt::Index>(i), rows_[i], j});
  }

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g,
                    Ipopt::Index& nnz_h_lag, IndexStyleEnum& index_style) override {
    n = c.n;
    m = static_cast<Ipopt::Index>(rows_.size());
    nnz_jac_g = static_cast<Ipopt::Index>(nz_.size());
    nnz_h_lag = 0;
    index_style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m,
                       Ipopt::Number* g_l, Ipopt::Number* g_u) override {
    c.p.bounds(x_l, x_u);
    std::vector<double> lo(static_cast<std::size_t>(c.m)), hi(lo.size());
    if (c.m > 0) c.p.constraint_bounds(lo.data(), hi.data());
    for (Ipopt::Index i = 0; i < m; ++i) {
      const std::size_t r = static_cast<std::size_t>(rows_[static_cast<std::size_t>(i)]);
      g_l[i] = std::isfinite(lo[r]) ? lo[r] : -2e19;
      g_u[i] = std::isfinite(hi[r]) ? hi[r] : 2e19;
    }
    return true;
  }
  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool, Ipopt::Number*,
                          Ipopt::Number*, Ipopt::Index, bool, Ipopt::Number*) override {
    if (init_x)
      for (Ipopt::Index j = 0; j < n; ++j) x[j] = z0_[static_cast<std::size_t>(j)];
    return true;
  }
  bool eval_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number& obj) override {
    if (!c.values(x)) return false;
    obj = c.f;
    return true;
  }
  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool, Ipopt::Number* grad) override {
    if (!c.gradients(x)) return false;
    for (Ipopt::Index j = 0; j < n; ++j) grad[j] = c.grad_f[static_cast<std::size_t>(j)];
    return true;
  }
  bool eval_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index m,
              Ipopt::Number* g) override {
    if (!c.values(x)) return false;
    for (Ipopt::Index i = 0; i < m; ++i)
      g[i] = c.g[static_cast<std::size_t>(rows_[static_cast<std::size_t>(i)])];
    return true;
  }
  bool eval_jac_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Index,
                  Ipopt::Index* iRow, Ipopt::Index* jCol, Ipopt::Number* values) override {
    if (!values) {  // the structure: row i of this solve is row rows_[i] of the problem
      for (std::size_t k = 0; k < nz_.size(); ++k) {
        iRow[k] = nz_[k].i;
        jCol[k] = nz_[k].j;
      }
      return true;
    }
    if (!c.gradients(x)) return false;
    const std::size_t n = static_cast<std::size_t>(c.n);
    for (std::size_t k = 0; k < nz_.size(); ++k)
      values[k] =
          c.jac[static_cast<std::size_t>(nz_[k].r) * n + static_cast<std::size_t>(nz_[k].j)];
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index n, const Ipopt::Number* x,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Index,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Number obj,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    z_final_.assign(x, x + n);
    f_final_ = obj;
  }
  bool intermediate_callback(Ipopt::AlgorithmMode, Ipopt::Index, Ipopt::Number, Ipopt::Number,
                             Ipopt::Number, Ipopt::Number, Ipopt::Number, Ipopt::Number,
                             Ipopt::Number, Ipopt::Number, Ipopt::Index, const Ipopt::IpoptData*,
                             Ipopt::IpoptCalculatedQuantities*) override {
    return !c.stopped();  // the cap or an exception ends the solve (User_Requested_Stop)
  }

  detail::CachedNlp& c;
  std::vector<double> z_final_;
  double f_final_ = 0;

 private:
  std::vector<int> rows_;
  struct Nonzero {
    Ipopt::Index i;  ///< row of this solve
    int r, j;        ///< row of the problem, variable
  };
  std::vector<Nonzero> nz_;  ///< row by row
  std::vector<double> z0_;
};

/// Each row's structural nonzeros (NlpProblem::depends).
std::vector<std::vector<int>> structure(const NlpProblem& p) {
  std::vector<std::vector<int>> cols(static_cast<std::size_t>(p.m()));
  for (int r = 0; r < p.m(); ++r)
    for (int j = 0; j < p.n(); ++j)
      if (p.depends(r, j)) cols[static_cast<std::size_t>(r)].push_back(j);
  return cols;
}

}  // namespace

std::optional<std::string> check_ipopt_option(const std::string& name, const OptionValue& v) {
  const std::lock_guard<std::mutex> lock(ipopt_mutex());
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = new Ipopt::IpoptApplication(false);  // no console
  auto o = app->Options();
  bool ok = false;
  if (const double* d = std::get_if<double>(&v)) ok = o->SetNumericValue(name, *d);
  if (const long long* i = std::get_if<long long>(&v)) {
    // Ipopt's integers are 32-bit: a larger value would be cut, not taken.
    if (*i < std::numeric_limits<Ipopt::Index>::min() ||
        *i > std::numeric_limits<Ipopt::Index>::max())
      return "Ipopt option " + name + " takes a 32-bit integer; " + std::to_string(*i) +
             " is out of range";
    ok = o->SetIntegerValue(name, static_cast<Ipopt::Index>(*i));
  }
  if (const std::string* str = std::get_if<std::string>(&v)) ok = o->SetStringValue(name, *str);
  if (ok) return std::nullopt;
  return "Ipopt does not take option " + name +
         " with this value (unknown name, wrong type or out of range)";
}

SolveResult solve_ipopt(NlpProblem& p, const std::vector<double>& z0, const SolverOptions& opts) {
  const std::lock_guard<std::mutex> lock(ipopt_mutex());  // never two Ipopt solves at once
  const auto t0 = std::chrono::steady_clock::now();
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  auto o = app->Options();
  o->SetStringValue("sb", "yes");
  o->SetIntegerValue("print_level", opts.ipopt.print_level);
  o->SetNumericValue("tol", opts.ipopt.tol);
  o->SetIntegerValue("max_iter", opts.ipopt.max_iter);
  o->SetStringValue("hessian_approximation", opts.ipopt.hessian_approximation);
  for (const auto& [name, v] : opts.extra) {
    bool ok = false;
    if (const double* d = std::get_if<double>(&v)) ok = o->SetNumericValue(name, *d);
    if (const long long* i = std::get_if<long long>(&v)) {
      if (*i < std::numeric_limits<Ipopt::Index>::min() ||
          *i > std::numeric_limits<Ipopt::Index>::max())
        throw std::invalid_argument("Ipopt option " + name + " out of the 32-bit range");
      ok = o->SetIntegerValue(name, static_cast<Ipopt::Index>(*i));
    }
    if (const std::string* s = std::get_if<std::string>(&v)) ok = o->SetStringValue(name, *s);
    if (!ok) throw std::invalid_argument("Ipopt rejected option " + name);
  }
  if (app->Initialize() != Ipopt::Solve_Succeeded)
    throw std::runtime_error("Ipopt failed to initialize");
  detail::CachedNlp c(p, opts.max_evals, nullptr);
  detail::RowExchange ex(p, opts.exchange_keep, opts.exchange);
  const std::vector<std::vector<int>> cols = structure(p);
  SolveResult res;
  res.used = "ipopt";
  res.z = z0;
  Ipopt::ApplicationReturnStatus st = Ipopt::Solve_Succeeded;
  detail::run_exchange(
      c, ex, res.z, res, [&](const std::vector<int>& rows, std::vector<double>& z) {
        if (opts.maxtime > 0) {  // the time left of the whole solve
          const double used =
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          if (used >= opts.maxtime) return false;
          o->SetNumericValue("max_cpu_time", opts.maxtime - used);
        }
        Adapter* raw = new Adapter(c, rows, cols, z);
        Ipopt::SmartPtr<Ipopt::TNLP> tnlp = raw;
        st = app->OptimizeTNLP(tnlp);
        if (!raw->z_final_.empty()) {
          z = raw->z_final_;
          res.f = raw->f_final_;
        }
        // An answer the solver itself does not stand by is not refined further.
        return !c.error && !c.capped &&
               (st == Ipopt::Solve_Succeeded || st == Ipopt::Solved_To_Acceptable_Level ||
                st == Ipopt::Feasible_Point_Found);
      });
  if (c.error) std::rethrow_exception(c.error);
  res.evals = c.evals;
  res.gradient_evals = c.grad_evals;
  if (c.capped) {
    res.status = "Maximum_Evaluations_Reached (User_Requested_Stop)";
    res.success = true;
  } else {
    res.status = status_name(st);
    res.success = st == Ipopt::Solve_Succeeded || st == Ipopt::Solved_To_Acceptable_Level ||
                  st == Ipopt::Feasible_Point_Found || st == Ipopt::Maximum_Iterations_Exceeded ||
                  st == Ipopt::Maximum_CpuTime_Exceeded;
  }
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace spm::optim
