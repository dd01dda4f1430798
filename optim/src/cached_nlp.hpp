// Internal to the solver adapters: the evaluation cache both NLopt and Ipopt need. Solvers ask
// for values and derivatives at the same point through several callbacks; this evaluates each
// point once, enforces the hard evaluation cap (its own count of solver calls and the problem's
// count of model evaluations), never passes a NaN or infinite value to the solver (a
// NonFiniteError stops it instead), and keeps any exception to rethrow after the solver
// returns (no exception crosses a callback).
#pragma once

#include <cmath>
#include <exception>
#include <functional>
#include <vector>

#include "spm/optim/nlp.hpp"

namespace spm::optim::detail {

class CachedNlp {
 public:
  /// `on_stop` tells the solver to stop (called on the cap or an exception).
  CachedNlp(NlpProblem& problem, int max_evals, std::function<void()> on_stop)
      : p(problem),
        n(problem.n()),
        m(problem.m()),
        g(static_cast<std::size_t>(m)),
        grad_f(static_cast<std::size_t>(n)),
        jac(static_cast<std::size_t>(m) * n),
        max_evals_(max_evals),
        on_stop_(std::move(on_stop)) {}

  /// f and g at z (cached). False if the point cannot be evaluated, or must not be (cap, stop).
  bool values(const double* z) {
    if (same(z_val_, z)) return val_ok_;
    if (stopped_) return false;
    if (evals >= max_evals_) {
      capped = true;
      stop();
      return false;
    }
    z_val_.assign(z, z + n);
    ++evals;
    try {
      if (!all_finite(z, static_cast<std::size_t>(n)))
        throw NonFiniteError("the solver proposed a non-finite point");
      val_ok_ = p.eval(z, f, g.data());
      if (!val_ok_ && p.capped()) {
        --evals;  // not evaluated: the problem's own budget was spent
        z_val_.clear();
        capped = true;
        stop();
        return false;
      }
      if (val_ok_ && !(std::isfinite(f) && all_finite(g.data(), g.size())))
        throw NonFiniteError("the objective or a constraint is not finite");
    } catch (...) {
      error = std::current_exception();
      val_ok_ = false;
      stop();
    }
    return val_ok_;
  }
  /// grad f and the Jacobian at z (cached), after values(z).
  bool gradients(const double* z) {
    if (same(z_grad_, z)) return grad_ok_;
    if (!values(z)) return false;
    z_grad_.assign(z, z + n);
    ++grad_evals;
    try {
      grad_ok_ = p.gradient(z, grad_f.data(), jac.data());
      if (grad_ok_ &&
          !(all_finite(grad_f.data(), grad_f.size()) && all_finite(jac.data(), jac.size())))
        throw NonFiniteError("a derivative of the objective or of a constraint is not finite");
    } catch (...) {
      error = std::current_exception();
      grad_ok_ = false;
      stop();
    }
    return grad_ok_;
  }
  bool stopped() const { return stopped_; }

  NlpProblem& p;
  const int n, m;
  std::exception_ptr error;
  bool capped = false;
  int evals = 0, grad_evals = 0;
  double f = 0;
  std::vector<double> g, grad_f, jac;  ///< jac row-major, m x n

 private:
  static bool all_finite(const double* v, std::size_t k) {
    for (std::size_t i = 0; i < k; ++i)
      if (!std::isfinite(v[i])) return false;
    return true;
  }
  bool same(const std::vector<double>& a, const double* z) const {
    if (a.size() != static_cast<std::size_t>(n)) return false;
    for (int j = 0; j < n; ++j)
      if (a[j] != z[j]) return false;
    return true;
  }
  void stop() {
    stopped_ = true;
    if (on_stop_) on_stop_();
  }
  int max_evals_;
  std::function<void()> on_stop_;
  std::vector<double> z_val_, z_grad_;
  bool val_ok_ = false, grad_ok_ = false, stopped_ = false;
};

}  // namespace spm::optim::detail
