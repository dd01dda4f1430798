// The study store: study.sqlite in the output folder, the durable record of a study (schema in
// docs/STORE.md). Every evaluation (design vector, metrics, feasibility and reason, fault, task
// and sequence number, time) and every finished task go into it in transactions as the study
// runs (SQLite WAL: a process killed at any instant leaves a consistent database); a resume
// takes finished tasks and stored evaluations from it instead of computing them again. Every
// row carries a checksum, verified on every read; a damaged store is refused, never read.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <utility>
#include <vector>

#include "spm/optim/journal.hpp"
#include "spm/optim/problem.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/store_codec.hpp"

struct sqlite3;
struct sqlite3_stmt;

namespace spm::studies {

/// A store that cannot be used as asked: a changed config on resume, a folder that holds another
/// study, an unreadable database. The message says what and how to go on (exit code 2).
class StoreRefused : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// How a run treats an output folder that already holds a study.
enum class OutputMode {
  Fresh,   ///< refuse a folder that holds a study's files
  Resume,  ///< continue the study stored there (or start one if there is none)
  Force    ///< delete the earlier study's files first
};

/// The file name of the store inside the output folder.
inline constexpr const char* kStoreFile = "study.sqlite";

/// An exclusive lock on an output folder for the life of the object: a second spmopt running
/// into the same folder is refused (StoreRefused) instead of mixing its results in or deleting
/// the live store. Two flocks: on the folder itself (the same inode for every run, so deleting
/// or replacing a file in it cannot bypass the lock) and on DIR/.spmopt.lock (a regular file,
/// never followed through a symbolic link; it also holds across NFS clients, where a folder's
/// lock is local to one machine). The kernel releases both when the process ends, however it
/// ends.
class FolderLock {
 public:
  explicit FolderLock(const std::string& dir);
  ~FolderLock();
  FolderLock(const FolderLock&) = delete;
  FolderLock& operator=(const FolderLock&) = delete;
  /// Whether this process holds a FolderLock on `dir` (the folder's inode, whatever its path).
  static bool held(const std::string& dir);

 private:
  int dir_fd_ = -1, file_fd_ = -1;
  std::pair<dev_t, ino_t> id_{};
};

/// Checks the output folder against `mode` before anything runs, and (Force) removes the files
/// an earlier study wrote there. Throws StoreRefused; Force throws std::logic_error unless this
/// process holds the folder's FolderLock (nothing a live run holds is ever deleted).
void check_output_folder(const std::string& dir, OutputMode mode);

/// The config's identity for the store: FNV-1a 64 of the resolved config (without study.threads,
/// which changes no result) and of the trajectory file's bytes, as 16 hex digits.
std::string config_hash(const StudyConfig& cfg);

/// The problem's identity, whatever the methods, budgets, names and threads: FNV-1a 64 of the
/// resolved design, gravity, trajectory (a CSV file's bytes, not its path), evaluation and
/// workspace blocks and of the study's variables, objectives and constraints, as 16 hex digits.
/// A reference front (study.reference_front) records the hash of the problem it was made for.
std::string problem_hash(const StudyConfig& cfg);

/// How many evaluations of `task` the store in `dir` holds, read without opening it for writing
/// (no run recorded, nothing changed): for an estimate before a resume. 0 when there is no
/// readable store; the store itself is checked when it is opened.
std::size_t stored_evaluations(const std::string& dir, const std::string& task);
/// Counts of failed or infeasible evaluations by reason, and the tasks whose solver failed.
struct FaultSummary {
  std::vector<std::pair<std::string, std::size_t>> by_reason;  ///< reason, count (sorted)
  struct FailedTask {
    std::string task, status, error;
  };
  std::vector<FailedTask> failed_tasks;
  std::size_t evaluations = 0;
};

class StudyStore : public optim::Journal {
 public:
  /// Opens `dir`/study.sqlite for `cfg`: creates it, or (resume) opens the one there, refusing
  /// one made for another config with a message listing the differences, and a damaged one
  /// (SQLite's integrity check, every row's checksum) naming what is damaged. `keys`: the design
  /// keys that vary (one column each).
  /// `cache`: keep every evaluation in memory for find() (fast lookups; a study of bounded
  /// evaluations). Without it the store holds in memory only what is pending (at most kFlushRows
  /// rows): find() looks a design up in the database, and a long task is read back a range or a
  /// row at a time (stored_range, each_evaluation): memory stays constant in the number of
  /// evaluations (a sweep).
  StudyStore(const std::string& dir, const StudyConfig& cfg, std::vector<std::string> keys,
             bool resume, bool cache = true);
  ~StudyStore() override;
  StudyStore(const StudyStore&) = delete;
  StudyStore& operator=(const StudyStore&) = delete;

  bool find(const std::vector<double>& x, optim::PointEval& out) override;
  void record(const std::string& task, std::size_t seq, const optim::PointEval& p) override;
  std::optional<optim::TaskRecord> finished(const std::string& task) override;
  std::vector<optim::PointEval> evaluations(const std::string& task) override;
  /// This config's stored evaluations of `task` with seq in [first, last), in seq order, each
  /// row checked; those an earlier run recorded count as reused.
  std::vector<std::pair<std::size_t, optim::PointEval>> stored_range(const std::string& task,
                                                                     std::size_t first,
                                                                     std::size_t last);
  /// evaluations(task) a row at a time, in constant memory: `fn` gets each in seq order (a gap,
  /// a damaged row or a count that differs from the task's record is refused as evaluations()
  /// refuses it) and returns false to end the reading early. Returns how many rows were read.
  /// `fn` must not call the store.
  std::size_t each_evaluation(const std::string& task,
                              const std::function<bool(const optim::PointEval&)>& fn);
  void finish(const std::string& task, const optim::TaskRecord& r) override;
  bool stop_requested() const override;
  bool replay(const std::string& task, const char* what, const double* z, int n,
              std::vector<double>& out) override;
  void keep(const std::string& task, const char* what, const double* z, int n,
            const std::vector<double>& values) override;

  /// Writes what is pending (one transaction).
  void flush();
  /// Ends this run: flushes, records the outcome ("complete", "interrupted by SIGINT", ...) in
  /// the runs table and the study's status in meta.
  void close_run(const std::string& outcome);
  FaultSummary faults();

  bool resumed() const { return resumed_; }  ///< an earlier run's store was opened
  /// The vectorized kernels (spm/simd.hpp's names) of the runs that opened this store, in the
  /// order they first ran; "unrecorded" first for the evaluations of a tool that did not record
  /// it.
  const std::vector<std::string>& simd_isas() const { return simd_isas_; }
  std::size_t stored_at_open() const { return stored_at_open_; }
  std::size_t tasks_at_open() const { return tasks_at_open_; }
  std::size_t reused() const;    ///< evaluations this run took from the store
  std::size_t replayed() const;  ///< solver steps (values, gradients) this run took from it
  const std::string& hash() const { return hash_; }
  const std::string& path() const { return path_; }
  int run_number() const { return run_; }

 private:
  struct Pending {
    std::string task;
    std::size_t seq;
    optim::PointEval p;
  };
  void exec(const char* sql);  ///< throws optim::JournalError
  void rollback_quietly();     ///< ends an open transaction, if any, without throwing
  void flush_locked();
  void bind_and_insert(const Pending& e, const std::string& recorded_at);
  void create_schema(const StudyConfig& cfg);
  void check_config(const StudyConfig& cfg);
  /// The evaluations table's checksummed columns (eval_columns_) and the insert statements.
  void prepare_columns();
  /// The checksum of the tables' definitions (sqlite_master; meta "schema_checksum").
  std::string schema_checksum();
  /// SQLite's integrity check of the whole file; throws (damaged) unless it finds it sound.
  void check_integrity();
  void load();
  /// Throws optim::JournalError: the store is damaged (`what`: the table and row), with what
  /// to do about it.
  [[noreturn]] void damaged(const std::string& what) const;
  /// damaged() for an evaluations row whose checksum fails (its task and seq in those cells).
  [[noreturn]] void damaged_evaluation(sqlite3_stmt* st, int task_col, int seq_col) const;
  /// The query of evaluations rows that load, find and stored_range read: x, fault, model,
  /// seconds, config_hash (4), task (5), seq (6), the checksummed columns from 7, checksum and
  /// id; `rest` after "FROM evaluations".
  std::string eval_query(const std::string& rest) const;
  /// Throws (damaged) unless such a row matches its checksum.
  void check_eval_row(sqlite3_stmt* st) const;
  /// Whether such a row was recorded before this store was opened (its id).
  bool recorded_earlier(sqlite3_stmt* st) const;
  /// Throws (damaged) unless a tasks row (its columns from cell 0) matches its checksum.
  void check_task_row(sqlite3_stmt* st) const;
  /// A finished task's checked row: its evaluations count and record, or nothing.
  std::optional<std::pair<std::size_t, std::string>> task_row(const std::string& task);
  std::string path_, hash_;
  std::vector<std::string> keys_;
  std::string eval_columns_;  ///< the evaluations table's columns but id and checksum, in order
  int eval_count_ = 0;        ///< how many
  codec::Layout layout_;      ///< how this store's model blobs read (its recorded columns)
  sqlite3* db_ = nullptr;
  sqlite3_stmt* insert_ = nullptr;
  mutable std::mutex m_;
  struct Known {
    optim::PointEval p;
    bool earlier;  ///< recorded by an earlier run
  };
  std::unordered_map<std::string, Known> by_x_;  ///< key: x's bytes
  std::vector<Pending> pending_;
  struct Kept {
    std::string task, what, z;
    std::vector<double> values;
  };
  std::vector<Kept> pending_kept_;
  /// A task's replay rows stay in memory for its first second: most tasks finish sooner and
  /// never need them written (a resume reruns such a task in less time than writing cost).
  struct Buffered {
    std::chrono::steady_clock::time_point first;
    std::vector<Kept> rows;
    bool written = false;  ///< older than that: its rows go to the store as they come
  };
  std::unordered_map<std::string, Buffered> buffered_;
  void write_buffers_locked();  ///< every buffered row to pending (a clean stop keeps all)
  std::unordered_map<std::string, std::vector<double>> kept_;  ///< an earlier run's replay rows
  sqlite3_stmt* keep_ = nullptr;
  std::chrono::steady_clock::time_point last_flush_;
  bool resumed_ = false;
  std::vector<std::string> simd_isas_;
  std::size_t stored_at_open_ = 0, tasks_at_open_ = 0, reused_ = 0, replayed_ = 0;
  int run_ = 0;
  bool cache_ = true;
  long long max_id_at_open_ = 0;  ///< the evaluations' largest id when the store was opened
};

}  // namespace spm::studies
