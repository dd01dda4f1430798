// A study's record of its work, for durability and resume (docs/STORE.md): every model
// evaluation (by task and sequence number) and every finished task (an optimize start, an
// NSGA-II run). The optimizers write to it and, on resume, take from it what was already done.
// The study store (studies/store.hpp) implements it over SQLite. Implementations are thread-safe.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace spm::optim {

struct PointEval;

/// Thrown inside a task when the study was asked to stop (SIGINT, SIGTERM): the task is left
/// unfinished, to be run again by a resume. Never reported as a fault.
class Interrupted : public std::runtime_error {
 public:
  Interrupted() : std::runtime_error("the study was interrupted") {}
};

/// The journal itself failed (a disk full, an I/O error): fatal for the study, never a solver's
/// or an evaluation's failure, so that nothing is recorded as done that was not.
class JournalError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What a finished optimize start leaves (its evaluations are in the journal under its name).
struct TaskRecord {
  std::uint64_t seed = 0;
  std::vector<double> x_start, x_end, z_end;
  double f = 0;
  std::string status, used, error;
  bool success = false, failed = false;
  int evals = 0, gradient_evals = 0;
  double seconds = 0;
  /// How many evaluations the task recorded (0..n-1): rows an earlier, interrupted run left
  /// beyond them are removed when it is marked finished.
  std::size_t evaluations = 0;
};

/// Model evaluations by design, and each task's evaluations by sequence number.
class EvaluationCache {
 public:
  virtual ~EvaluationCache() = default;
  /// The stored model evaluation of exactly `x` (bitwise), if any: fills the model's part of
  /// `out` (x, design_feasible, infeasibility, fault, metrics, workspace, seconds); the
  /// problem-dependent fields are left for finish_point().
  virtual bool find(const std::vector<double>& x, PointEval& out) = 0;
  /// Records evaluation number `seq` of task `task` (replacing an earlier run's record of it).
  virtual void record(const std::string& task, std::size_t seq, const PointEval& p) = 0;
  /// A task's evaluations in order (model part, as find() fills them).
  virtual std::vector<PointEval> evaluations(const std::string& task) = 0;
};

/// Which tasks are finished, and what a gradient-based solver asked in an unfinished one.
class TaskLog {
 public:
  virtual ~TaskLog() = default;
  /// The record of a finished task, or nothing.
  virtual std::optional<TaskRecord> finished(const std::string& task) = 0;
  /// Marks `task` finished (durably, with every evaluation recorded before).
  virtual void finish(const std::string& task, const TaskRecord& r) = 0;
  /// A gradient-based solver's view of an unfinished task, so that its resume asks the model
  /// nothing it asked before: `what` ("values": the NLP's f and g; "gradient": grad f and the
  /// Jacobian) at the exact point z, as kept by an earlier run. Kept until the task finishes.
  virtual bool replay(const std::string& task, const char* what, const double* z, int n,
                      std::vector<double>& out) {
    (void)task, (void)what, (void)z, (void)n, (void)out;
    return false;
  }
  virtual void keep(const std::string& task, const char* what, const double* z, int n,
                    const std::vector<double>& values) {
    (void)task, (void)what, (void)z, (void)n, (void)values;
  }
};

/// Whether the run must stop (SIGINT, SIGTERM, a test).
class StopSignal {
 public:
  virtual ~StopSignal() = default;
  /// True once the run must stop.
  virtual bool stop_requested() const = 0;
};

/// The three together, as a study's store provides them.
class Journal : public EvaluationCache, public TaskLog, public StopSignal {};

}  // namespace spm::optim
