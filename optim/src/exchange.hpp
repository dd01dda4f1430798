// Internal to the solver adapters: the exchange (an active-set method for semi-infinite
// problems) over a problem's per-sample rows (NlpProblem::row_family). A solve is given the
// ordinary rows and, of each family, the rows near its largest violation and its local maxima
// over the samples; its answer is then checked on every row, and the peaks of the violation
// (beyond what the solver allowed on the rows it had) are added before solving again from that
// answer.
// The set only grows, so the loop ends; after kMaxRounds it takes every row. An answer is
// accepted only once no row of the problem is violated beyond that tolerance.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <vector>

#include "cached_nlp.hpp"
#include "spm/optim/nlp.hpp"

namespace spm::optim::detail {

class RowExchange {
 public:
  static constexpr int kMaxRounds = 8;  ///< then every row (the full problem) in the last round
  static constexpr double kTol = 1e-8;  ///< absolute violation a dropped row may have at least

  /// `enabled` false: every row from the start (one round).
  RowExchange(const NlpProblem& p, double keep, bool enabled)
      : m_(p.m()),
        keep_(keep),
        lo_(static_cast<std::size_t>(m_)),
        hi_(lo_.size()),
        in_(lo_.size()) {
    if (m_ > 0) p.constraint_bounds(lo_.data(), hi_.data());
    std::map<int, std::vector<std::pair<std::size_t, int>>> fam;
    for (int r = 0; r < m_; ++r) {
      std::size_t k = 0;
      const int f = enabled ? p.row_family(r, k) : -1;
      if (f < 0 || lo_[r] == hi_[r])
        add(r);  // an ordinary row or an equality: always given
      else
        fam[f].push_back({k, r});
    }
    for (auto& [f, rows] : fam) {
      std::sort(rows.begin(), rows.end());
      std::vector<int> v;
      for (const auto& kr : rows) v.push_back(kr.second);
      families_.push_back(std::move(v));
    }
  }

  /// Row r's violation at g: > 0 violated, <= 0 its slack (-infinity: no finite bound).
  double violation(const double* g, int r) const {
    double v = -std::numeric_limits<double>::infinity();
    if (std::isfinite(hi_[r])) v = g[r] - hi_[r];
    if (std::isfinite(lo_[r])) v = std::max(v, lo_[r] - g[r]);
    return v;
  }
  /// Adds, of each family, the rows within `keep` of its largest violation and its local
  /// maxima over the samples (strict on the later side: one row of a plateau).
  void add_near_active(const double* g) {
    for_each_family(g, [&](const std::vector<int>& rows, const std::vector<double>& s, double top) {
      for (std::size_t i = 0; i < rows.size(); ++i)
        if (s[i] >= top - keep_ || local_max(s, i)) add(rows[i]);
    });
  }
  /// The largest violation at g over the rows given to the solver (0 if none is violated).
  double kept_violation(const double* g) const {
    double v = 0;
    for (int r : active_) v = std::max(v, violation(g, r));
    return v;
  }
  /// Adds, of each family, the local maxima of its violation at g that exceed max(kTol, the
  /// kept rows' largest violation): the rows that keep the answer from being accepted (a family
  /// violated anywhere has one at least, its largest). Returns how many.
  int add_violated(const double* g) {
    const double tol = std::max(kTol, kept_violation(g));
    int added = 0;
    for_each_family(g, [&](const std::vector<int>& rows, const std::vector<double>& s, double) {
      for (std::size_t i = 0; i < rows.size(); ++i)
        if (!in_[rows[i]] && s[i] > tol && local_max(s, i)) {
          add(rows[i]);
          ++added;
        }
    });
    return added;
  }
  /// How many rows left out of the set are violated at g by more than max(kTol, the kept rows'
  /// largest violation) (add_violated's test, without adding).
  int count_violated(const double* g) {
    const double tol = std::max(kTol, kept_violation(g));
    int n = 0;
    for_each_family(g, [&](const std::vector<int>& rows, const std::vector<double>& s, double) {
      for (std::size_t i = 0; i < rows.size(); ++i)
        if (!in_[rows[i]] && s[i] > tol) ++n;
    });
    return n;
  }
  void add_all() {
    for (int r = 0; r < m_; ++r) add(r);
  }
  bool all() const { return static_cast<int>(active_.size()) == m_; }
  /// The rows given to the next solve, in the problem's order.
  std::vector<int> active() const {
    std::vector<int> a = active_;
    std::sort(a.begin(), a.end());
    return a;
  }
  int size() const { return static_cast<int>(active_.size()); }

 private:
  /// Calls f(rows, violations, largest) for each family at g.
  template <class F>
  void for_each_family(const double* g, F&& f) const {
    std::vector<double> s;
    for (const auto& rows : families_) {
      s.resize(rows.size());
      double top = -std::numeric_limits<double>::infinity();
      for (std::size_t i = 0; i < rows.size(); ++i) {
        s[i] = violation(g, rows[i]);
        top = std::max(top, s[i]);
      }
      f(rows, s, top);
    }
  }
  /// Whether s[i] is a finite local maximum (>= the one before, > the one after).
  static bool local_max(const std::vector<double>& s, std::size_t i) {
    const double ninf = -std::numeric_limits<double>::infinity();
    const double before = i > 0 ? s[i - 1] : ninf, after = i + 1 < s.size() ? s[i + 1] : ninf;
    return std::isfinite(s[i]) && s[i] >= before && s[i] > after;
  }
  void add(int r) {
    if (in_[r]) return;
    in_[r] = 1;
    active_.push_back(r);
  }
  int m_;
  double keep_;
  std::vector<double> lo_, hi_;
  std::vector<char> in_;
  std::vector<int> active_;
  std::vector<std::vector<int>> families_;  ///< each family's rows in sample order
};

/// Runs the exchange: `solve(rows, z)` solves over `rows` from z and leaves its answer in z,
/// returning false when the solve must end there (the cap, an error, a stop: its answer is
/// not checked). Fills res.rounds, rows_kept, rows_total.
template <class Solve>
void run_exchange(CachedNlp& c, RowExchange& ex, std::vector<double>& z, SolveResult& res,
                  Solve&& solve) {
  res.rows_total = c.m;
  if (!ex.all()) {
    if (c.values(z.data()))
      ex.add_near_active(c.g.data());
    else if (!c.stopped())
      ex.add_all();  // the start cannot be evaluated: nothing to choose the rows by
  }
  for (int round = 1;; ++round) {
    res.rounds = round;
    res.rows_kept = ex.size();
    if (c.stopped() || !solve(ex.active(), z)) {
      // Ended by a limit, an error or a stop before its answer was accepted: with rows left
      // out, that answer is unverified unless it can still be checked (and meets every row).
      res.rows_verified =
          ex.all() || (!c.stopped() && c.values(z.data()) && ex.count_violated(c.g.data()) == 0);
      return;
    }
    if (ex.all()) return;
    if (!c.values(z.data())) {  // the answer cannot be checked: the solver's word stands
      res.rows_verified = false;
      return;
    }
    if (ex.add_violated(c.g.data()) == 0) return;  // every row met: accepted
    ex.add_near_active(c.g.data());
    if (round + 1 >= RowExchange::kMaxRounds) ex.add_all();
  }
}

}  // namespace spm::optim::detail
