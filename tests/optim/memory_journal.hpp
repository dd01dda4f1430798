// A journal in memory for the optimizer tests: what the optimizers record, and the lookups a
// resume needs (stored evaluations by exact x, finished tasks, kept solver steps). It keeps the
// journal's contract as the study store does: tests/studies/test_journal_contract.cpp runs the
// same checks on both.
#pragma once

#include <atomic>
#include <map>
#include <mutex>
#include <string>
#include <vector>

#include "spm/optim/journal.hpp"
#include "spm/optim/problem.hpp"

namespace spm::optim::test {

/// A journal in memory, with the lookups a resume needs.
class MemoryJournal : public Journal {
 public:
  static std::string key(const double* z, std::size_t n) {
    return std::string(reinterpret_cast<const char*>(z), n * sizeof(double));
  }
  bool find(const std::vector<double>& x, PointEval& out) override {
    std::lock_guard<std::mutex> l(m);
    const auto it = by_x.find(key(x.data(), x.size()));
    if (it == by_x.end()) return false;
    out = it->second;
    return true;
  }
  void record(const std::string& task, std::size_t seq, const PointEval& p) override {
    std::lock_guard<std::mutex> l(m);
    rows[task][seq] = p;
    by_x.emplace(key(p.x.data(), p.x.size()), p);
  }
  std::optional<TaskRecord> finished(const std::string& task) override {
    std::lock_guard<std::mutex> l(m);
    const auto it = done.find(task);
    return it == done.end() ? std::nullopt : std::optional<TaskRecord>(it->second);
  }
  std::vector<PointEval> evaluations(const std::string& task) override {
    std::lock_guard<std::mutex> l(m);
    std::vector<PointEval> out;
    for (const auto& [seq, p] : rows[task]) out.push_back(p);
    return out;
  }
  void finish(const std::string& task, const TaskRecord& r) override {
    std::lock_guard<std::mutex> l(m);
    done[task] = r;
    // As the store: rows an earlier, interrupted run left beyond the task's own are removed.
    auto& t = rows[task];
    t.erase(t.lower_bound(r.evaluations), t.end());
  }
  bool stop_requested() const override { return stop; }
  bool replay(const std::string& task, const char* what, const double* z, int n,
              std::vector<double>& out) override {
    std::lock_guard<std::mutex> l(m);
    const auto it = kept.find(task + what + key(z, static_cast<std::size_t>(n)));
    if (it == kept.end()) return false;
    out = it->second;
    ++replayed[what];
    return true;
  }
  void keep(const std::string& task, const char* what, const double* z, int n,
            const std::vector<double>& values) override {
    std::lock_guard<std::mutex> l(m);
    kept[task + what + key(z, static_cast<std::size_t>(n))] = values;
    ++kept_count[what];
  }
  std::mutex m;
  std::map<std::string, PointEval> by_x;
  std::map<std::string, std::map<std::size_t, PointEval>> rows;
  std::map<std::string, TaskRecord> done;
  std::map<std::string, std::vector<double>> kept;
  std::map<std::string, int> replayed, kept_count;
  std::atomic<bool> stop{false};
};

}  // namespace spm::optim::test
