// A task run in another process than the one that owns the study's journal (an MPI worker
// rank's optimize start or Pareto subproblem): what the task writes to its journal is kept, sent
// to the owner and written into the real journal there, which then finds the task finished
// (docs/STORE.md; studies/cluster.hpp carries the writes between ranks).
#pragma once

#include <cstddef>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "spm/optim/journal.hpp"
#include "spm/optim/problem.hpp"

namespace spm::optim {

/// Every write of some tasks to a journal, in the order each task made them.
struct JournalWrites {
  struct Evaluation {
    std::string task;
    std::size_t seq = 0;
    PointEval p;  ///< the model part (what a journal stores)
  };
  struct Kept {
    std::string task, what;
    std::vector<double> z, values;
  };
  struct Finished {
    std::string task;
    TaskRecord record;
  };
  std::vector<Evaluation> evaluations;
  std::vector<Kept> kept;
  std::vector<Finished> finished;

  /// Writes them into `j`: the evaluations and kept steps, then the finished tasks (a task is
  /// marked finished once its evaluations are recorded, as the journal requires).
  void write_to(Journal& j) const;
  /// Appends `o`'s writes.
  void append(JournalWrites&& o);
};

/// A journal that keeps what is written to it (thread-safe), as a worker's task sees it: it
/// finds the evaluations it kept (never an earlier run's: the owner hands out only unfinished
/// tasks), knows no finished task and replays nothing, and stops when `stop` says so.
class CapturingJournal final : public Journal {
 public:
  explicit CapturingJournal(const StopSignal* stop = nullptr) : stop_(stop) {}
  bool find(const std::vector<double>& x, PointEval& out) override;
  void record(const std::string& task, std::size_t seq, const PointEval& p) override;
  std::vector<PointEval> evaluations(const std::string& task) override;
  std::optional<TaskRecord> finished(const std::string& task) override;
  void finish(const std::string& task, const TaskRecord& r) override;
  void keep(const std::string& task, const char* what, const double* z, int n,
            const std::vector<double>& values) override;
  bool stop_requested() const override { return stop_ && stop_->stop_requested(); }
  /// What was written since the last take() (and forgets it).
  JournalWrites take();

 private:
  const StopSignal* stop_;
  std::mutex m_;
  JournalWrites w_;
  std::map<std::string, PointEval> by_x_;  ///< the bytes of x -> its first evaluation
  std::map<std::string, std::map<std::size_t, PointEval>> by_task_;  ///< until take()
};

}  // namespace spm::optim
