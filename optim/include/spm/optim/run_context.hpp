// How a problem is run, apart from the problem itself (as OpenMDAO attaches a recorder to the
// driver, not to the problem): where its evaluations are recorded and finished tasks found,
// its tasks' names, a stop signal, progress counters and test hooks. optimize() and the Pareto
// methods take one; a ProblemSpec carries none of it.
#pragma once

#include <atomic>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "spm/optim/journal.hpp"

namespace spm::optim {

/// Live counters for a progress display (read by another thread).
struct Progress {
  std::atomic<std::size_t> evaluations{0}, starts_done{0};
  std::atomic<double> best_scaled{std::numeric_limits<double>::infinity()};  ///< minimized, scaled
};

struct RunContext {
  /// Where evaluations are recorded and finished tasks found (null: nowhere). Not owned.
  Journal* journal = nullptr;
  /// When set and true, the run stops: the current tasks end Interrupted. Not owned.
  const StopSignal* stop = nullptr;
  /// Tasks are named task_prefix + "start <s>" (a Pareto subproblem: its label + "/").
  std::string task_prefix;
  Progress* progress = nullptr;  ///< counters to update, or null
  /// Tests only: called before each model evaluation; what it throws becomes that evaluation's
  /// fault.
  std::function<void(const std::vector<double>&)> before_evaluation;

  /// Recording to `j` and stopping when it says so.
  static RunContext recording_to(Journal& j) {
    RunContext c;
    c.journal = &j;
    c.stop = &j;
    return c;
  }
  bool stop_requested() const { return stop && stop->stop_requested(); }
  /// The same context for a part of the run whose tasks are named with `more` after the prefix.
  RunContext nested(const std::string& more) const {
    RunContext c = *this;
    c.task_prefix += more;
    return c;
  }
};

}  // namespace spm::optim
