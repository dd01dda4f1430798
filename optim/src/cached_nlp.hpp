// Internal to the solver adapters: the evaluation cache both NLopt and Ipopt need. Solvers ask
// for values and derivatives at the same point through several callbacks; this evaluates each
// point once, enforces the hard evaluation cap, and keeps any exception to rethrow after the
// solver returns (no exception crosses a callback).
#pragma once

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
      val_ok_ = p.eval(z, f, g.data());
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
