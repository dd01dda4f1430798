// NLopt adapter (C API): bounds, inequality and equality rows, AUGLAG for the algorithms that
// take no nonlinear constraints, the exchange over per-sample rows for LD_MMA (exchange.hpp), a
// hard evaluation cap, no exception across a callback.
#include <nlopt.h>

#include <chrono>
#include <cmath>
#include <exception>
#include <memory>
#include <stdexcept>

#include "cached_nlp.hpp"
#include "exchange.hpp"
#include "spm/optim/nlp.hpp"

namespace spm::optim {

namespace {

/// The NLopt view of the problem: the rows a solve is given (all of them, or the exchange's
/// active set) split into inequalities and equalities, over the shared evaluation cache.
struct Ctx : detail::CachedNlp {
  std::vector<double> g_lo, g_hi;
  // NLopt rows: (row of g, +1: g - hi <= 0, -1: lo - g <= 0); equalities g - lo = 0.
  std::vector<std::pair<int, int>> ineq;
  std::vector<int> eq;
  nlopt_opt outer = nullptr;

  Ctx(NlpProblem& prob, int cap)
      : CachedNlp(prob, cap, [this] {
          if (outer) nlopt_force_stop(outer);
        }) {
    g_lo.resize(m);
    g_hi.resize(m);
    if (m > 0) p.constraint_bounds(g_lo.data(), g_hi.data());
  }
  /// The rows the next solve is given.
  void set_rows(const std::vector<int>& rows) {
    ineq.clear();
    eq.clear();
    for (int r : rows) {
      if (g_lo[r] == g_hi[r]) {
        eq.push_back(r);
        continue;
      }
      if (std::isfinite(g_hi[r])) ineq.push_back({r, +1});
      if (std::isfinite(g_lo[r])) ineq.push_back({r, -1});
    }
  }
};

double objective(unsigned n, const double* z, double* grad, void* data) {
  Ctx& c = *static_cast<Ctx*>(data);
  const bool ok = grad ? c.gradients(z) && c.values(z) : c.values(z);
  if (!ok) {
    if (grad)
      for (unsigned j = 0; j < n; ++j) grad[j] = 0;
    return c.p.penalty();
  }
  if (grad)
    for (unsigned j = 0; j < n; ++j) grad[j] = c.grad_f[j];
  return c.f;
}

void inequalities(unsigned mr, double* result, unsigned n, const double* z, double* grad,
                  void* data) {
  Ctx& c = *static_cast<Ctx*>(data);
  const bool ok = grad ? c.gradients(z) && c.values(z) : c.values(z);
  for (unsigned k = 0; k < mr; ++k) {
    const auto [r, sgn] = c.ineq[k];
    result[k] = ok ? (sgn > 0 ? c.g[r] - c.g_hi[r] : c.g_lo[r] - c.g[r]) : c.p.violation();
    if (grad)
      for (unsigned j = 0; j < n; ++j)
        grad[k * n + j] = ok ? sgn * c.jac[static_cast<std::size_t>(r) * n + j] : 0.0;
  }
}

void equalities(unsigned mr, double* result, unsigned n, const double* z, double* grad,
                void* data) {
  Ctx& c = *static_cast<Ctx*>(data);
  const bool ok = grad ? c.gradients(z) && c.values(z) : c.values(z);
  for (unsigned k = 0; k < mr; ++k) {
    const int r = c.eq[k];
    result[k] = ok ? c.g[r] - c.g_lo[r] : c.p.violation();
    if (grad)
      for (unsigned j = 0; j < n; ++j)
        grad[k * n + j] = ok ? c.jac[static_cast<std::size_t>(r) * n + j] : 0.0;
  }
}

constexpr double kMmaDualMaxeval = 1000;

struct OptDeleter {
  void operator()(nlopt_opt o) const { nlopt_destroy(o); }
};
using OptPtr = std::unique_ptr<std::remove_pointer_t<nlopt_opt>, OptDeleter>;

void check(nlopt_result r, const std::string& what) {
  if (r < 0)
    throw std::invalid_argument("NLopt rejected " + what + " (" + nlopt_result_to_string(r) + ")");
}

void configure(nlopt_opt o, const SolverOptions& opts, const std::vector<double>& lo,
               const std::vector<double>& hi, bool extra) {
  check(nlopt_set_lower_bounds(o, lo.data()), "the lower bounds");
  check(nlopt_set_upper_bounds(o, hi.data()), "the upper bounds");
  check(nlopt_set_xtol_rel(o, opts.nlopt.xtol_rel), "xtol_rel");
  if (opts.nlopt.ftol_rel > 0) check(nlopt_set_ftol_rel(o, opts.nlopt.ftol_rel), "ftol_rel");
  check(nlopt_set_maxeval(o, opts.max_evals), "maxeval");
  if (opts.maxtime > 0) check(nlopt_set_maxtime(o, opts.maxtime), "maxtime");
  if (opts.nlopt.population > 0)
    check(nlopt_set_population(o, static_cast<unsigned>(opts.nlopt.population)), "population");
  if (extra && nlopt_get_algorithm(o) == NLOPT_LD_MMA) {
    // MMA solves its dual subproblem to 100000 evaluations by default, which costs far more
    // than the model per iteration; 1000 unless the options say otherwise.
    bool given = false;
    for (const auto& kv : opts.extra) given = given || kv.first == "dual_maxeval";
    if (!given) check(nlopt_set_param(o, "dual_maxeval", kMmaDualMaxeval), "dual_maxeval");
  }
  if (extra)
    for (const auto& [name, v] : opts.extra) {
      const double* d = std::get_if<double>(&v);
      const long long* i = std::get_if<long long>(&v);
      check(nlopt_set_param(o, name.c_str(), d ? *d : static_cast<double>(*i)),
            "parameter " + name);
    }
}

}  // namespace

SolveResult solve_nlopt(NlpProblem& p, const std::vector<double>& z0, const SolverOptions& opts) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::string name = opts.algorithm.substr(6);  // after "nlopt:"
  const AlgorithmInfo* info = find_algorithm(opts.algorithm);
  const nlopt_algorithm base = nlopt_algorithm_from_string(name.c_str());
  if (static_cast<int>(base) < 0 || !info)
    throw std::invalid_argument("unknown NLopt algorithm " + name);
  Ctx c(p, opts.max_evals);
  const unsigned n = static_cast<unsigned>(c.n);
  std::vector<double> lo(n), hi(n);
  p.bounds(lo.data(), hi.data());
  // MMA's dual subproblem grows with every row: it gets the exchange over per-sample rows.
  detail::RowExchange ex(p, opts.exchange_keep, opts.exchange && base == NLOPT_LD_MMA);
  SolveResult res;
  std::vector<double> z = z0;
  for (unsigned j = 0; j < n; ++j) z[j] = std::min(std::max(z[j], lo[j]), hi[j]);
  res.z = z;
  nlopt_result r = NLOPT_SUCCESS;
  double f = 0;
  detail::run_exchange(
      c, ex, res.z, res, [&](const std::vector<int>& active, std::vector<double>& zr) {
        c.set_rows(active);
        const bool rows = !c.ineq.empty() || !c.eq.empty();
        const bool mma_eq = base == NLOPT_LD_MMA && !c.eq.empty();
        const bool wrap = rows && (!info->constraints || mma_eq);
        SolverOptions round = opts;  // the evaluations and time left of the whole solve
        round.max_evals = std::max(1, opts.max_evals - c.evals);
        if (opts.maxtime > 0) {
          const double used =
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          if (used >= opts.maxtime) return false;
          round.maxtime = opts.maxtime - used;
        }
        OptPtr local;
        OptPtr outer;
        if (wrap) {
          outer.reset(nlopt_create(mma_eq ? NLOPT_AUGLAG_EQ : NLOPT_AUGLAG, n));
          local.reset(nlopt_create(base, n));
          configure(local.get(), round, lo, hi, true);
          configure(outer.get(), round, lo, hi, false);
          check(nlopt_set_local_optimizer(outer.get(), local.get()),
                "the AUGLAG subsidiary " + name);
          res.used = std::string(mma_eq ? "NLOPT_AUGLAG_EQ" : "NLOPT_AUGLAG") + " + " + name;
        } else {
          outer.reset(nlopt_create(base, n));
          configure(outer.get(), round, lo, hi, true);
          res.used = name;
        }
        c.outer = outer.get();
        check(nlopt_set_min_objective(outer.get(), objective, &c), "the objective");
        if (!c.ineq.empty()) {
          const std::vector<double> tol(c.ineq.size(), 1e-8);
          check(nlopt_add_inequality_mconstraint(outer.get(), static_cast<unsigned>(c.ineq.size()),
                                                 inequalities, &c, tol.data()),
                "inequality constraints for " + name);
        }
        if (!c.eq.empty()) {
          const std::vector<double> tol(c.eq.size(), 1e-8);
          check(nlopt_add_equality_mconstraint(outer.get(), static_cast<unsigned>(c.eq.size()),
                                               equalities, &c, tol.data()),
                "equality constraints for " + name);
        }
        if (opts.nlopt.initial_step > 0) {
          // A share of each bounded variable's range, also for a variable at or next to a bound:
          // NLopt's own choice there is 0.75 times the distance to the bound, which freezes a
          // variable that a warm start left a rounding error away from it.
          for (nlopt_opt o : {outer.get(), local.get()}) {
            if (!o) continue;
            std::vector<double> dx(n);
            check(nlopt_get_initial_step(o, zr.data(), dx.data()), "the initial step");
            for (unsigned j = 0; j < n; ++j)
              if (std::isfinite(lo[j]) && std::isfinite(hi[j]) && hi[j] > lo[j])
                dx[j] = opts.nlopt.initial_step * (hi[j] - lo[j]);
            check(nlopt_set_initial_step(o, dx.data()), "the initial step");
          }
        }
        // NLopt's random numbers are per thread: seed here, in the thread that solves.
        nlopt_srand(static_cast<unsigned long>(opts.nlopt.seed));
        r = nlopt_optimize(outer.get(), zr.data(), &f);
        c.outer = nullptr;
        // Refined further only from an answer the solver converged to.
        return !c.error && !c.capped &&
               (r == NLOPT_SUCCESS || r == NLOPT_FTOL_REACHED || r == NLOPT_XTOL_REACHED ||
                r == NLOPT_STOPVAL_REACHED);
      });
  if (c.error) std::rethrow_exception(c.error);
  res.f = f;
  res.evals = c.evals;
  res.gradient_evals = c.grad_evals;
  if (r == NLOPT_FORCED_STOP && c.capped) {
    res.status = "MAXEVAL_REACHED";
    res.success = true;
  } else {
    res.status = nlopt_result_to_string(r);
    res.success = r > 0;
  }
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace spm::optim
