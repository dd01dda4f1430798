// Studies across the ranks of an MPI job (Open MPI; README "Running on a cluster"). Rank 0
// reads the config, owns the output folder and the study store and writes every output; the
// other ranks (workers) evaluate what rank 0 hands them and write nothing. Work is handed out
// dynamically, a chunk at a time, as ranks finish (feasible and infeasible designs take very
// different times), and rank 0 evaluates chunks itself between its messages. Results are
// recorded under their own index, so the outputs do not depend on which rank computed what.
//
// Without MPI (built without it, or a process not started by mpirun) there is one rank and
// every function here is a no-op.
#pragma once

#include <cstdint>
#include <cstring>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "spm/optim/capture.hpp"
#include "spm/optim/problem.hpp"

namespace spm::studies::cluster {

using Bytes = std::vector<char>;

// A byte buffer written and read in order (both ends run this tool on the same architecture:
// mpirun starts one executable).
struct Writer {
  Bytes b;
  template <class T>
  void put(const T& v) {
    put_bytes(&v, sizeof(T));
  }
  void put_bytes(const void* p, std::size_t n) {
    if (n == 0) return;
    const std::size_t at = b.size();
    b.resize(at + n);
    std::memcpy(b.data() + at, p, n);
  }
  /// Its size, then its elements.
  template <class V>
  void put_vector(const V& v) {
    put(static_cast<std::uint64_t>(v.size()));
    put_bytes(v.data(), v.size() * sizeof(typename V::value_type));
  }
};
struct Reader {
  const Bytes& b;
  std::size_t at = 0;
  template <class T>
  T get() {
    if (at + sizeof(T) > b.size()) throw std::runtime_error("MPI: a message is cut short");
    T v;
    std::memcpy(&v, b.data() + at, sizeof(T));
    at += sizeof(T);
    return v;
  }
  void get_bytes(void* p, std::size_t n) {
    if (at + n > b.size()) throw std::runtime_error("MPI: a message is cut short");
    std::memcpy(p, b.data() + at, n);
    at += n;
  }
  /// What Writer::put_vector wrote, into `v`.
  template <class V>
  void get_vector(V& v) {
    const auto n = get<std::uint64_t>();
    if (n > (b.size() - at) / sizeof(typename V::value_type))
      throw std::runtime_error("MPI: a message is cut short");
    v.resize(n);
    get_bytes(v.data(), v.size() * sizeof(typename V::value_type));
  }
};

/// `writes` as bytes (each evaluation's model part exactly, as the store's codec writes it),
/// and back.
Bytes pack_writes(const optim::JournalWrites& writes);
optim::JournalWrites unpack_writes(const Bytes& b);
void put_writes(Writer& w, const optim::JournalWrites& writes);
optim::JournalWrites get_writes(Reader& r);

/// MPI_Init_thread (MPI_THREAD_FUNNELED: only the main thread calls MPI) when the process was
/// started by mpirun (Open MPI's OMPI_COMM_WORLD_SIZE or PMIx's PMIX_RANK in the environment),
/// MPI_Finalize at the end of its scope. A process started without mpirun never initializes
/// MPI (one rank).
class Session {
 public:
  Session(int& argc, char**& argv);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
};

int rank();  ///< this process's rank (0 without MPI)
int size();  ///< the ranks of the job (1 without MPI)
inline bool is_root() { return rank() == 0; }

/// What a worker is asked to evaluate: the indices of one chunk of a study's points.
using Indices = std::vector<std::uint64_t>;
/// Evaluates the points `idx` (in parallel inside the rank), one PointEval per index, in order.
using Evaluate = std::function<std::vector<optim::PointEval>(const Indices& idx)>;

/// Rank 0's side of a farm of points. `next` fills the next chunk of indices to evaluate
/// (false when none is left); `evaluate` is rank 0's own evaluation of a chunk; `record` is
/// called on rank 0's thread for every point, from whichever rank computed it (not in index
/// order); `stop` is polled between chunks (a stop request: no new chunk is handed out, the
/// ones out are received and recorded). Each worker holds up to two chunks, so that it never
/// waits for rank 0. With one rank: `evaluate` on every chunk.
/// The model part of each PointEval crosses ranks exactly (the store's codec: every metric,
/// NaN and infinities included), with its fault and time; `x` and the problem's part are the
/// caller's to fill in `record`.
void farm(const std::function<bool(Indices&)>& next, const Evaluate& evaluate,
          const std::function<void(std::uint64_t, optim::PointEval&&)>& record,
          const std::function<bool()>& stop);

/// A worker's side: serves farm() chunks with `evaluate` until rank 0 ends the farm.
void serve_farm(const Evaluate& evaluate);

/// A farm's `next` over the tasks 0..n-1 in order, `chunk` of them at a time (the last chunk
/// shorter).
std::function<bool(Indices&)> in_chunks(std::size_t n, std::size_t chunk);

/// Runs the tasks `idx` of a farm, their results packed (a chunk's bytes).
using RunChunk = std::function<Bytes(const Indices& idx)>;
/// farm() for any task: `run` is rank 0's own run of a chunk, `receive` gets each chunk's bytes
/// on rank 0's thread (from whichever rank ran it), and each worker holds up to `held` chunks
/// (1 for long tasks: an optimize start, a Pareto subproblem). Once `stop` says so (or a chunk
/// fails), no chunk is handed out and the workers are told (stop_ordered()): their tasks end
/// Interrupted and come back. With one rank: `run` and `receive` on each chunk.
void farm_tasks(const std::function<bool(Indices&)>& next, const RunChunk& run,
                const std::function<void(const Indices&, const Bytes&)>& receive,
                const std::function<bool()>& stop, int held);
/// A worker's side of farm_tasks(): runs each chunk with `run` until rank 0 ends the farm.
void serve_tasks(const RunChunk& run);
/// A worker serving a farm: whether rank 0 stopped it (a stop request on rank 0).
bool stop_ordered();
/// The stop signal of a task a worker runs for rank 0: rank 0 stopped the farm, or this process
/// got SIGINT or SIGTERM.
class WorkerStop final : public optim::StopSignal {
 public:
  bool stop_requested() const override;
};

/// What a farm runs: a sweep's grid points (indices into the grid), design points (indices
/// into the points the order carries: NSGA-II's population or offspring), an optimize study's
/// starts, Pareto subproblems (indices into the subproblems the order carries), or the parts
/// of an evaluate study's workspace.
enum FarmKind {
  kFarmSweep = 0,
  kFarmDesignPoints = 1,
  kFarmStarts = 2,
  kFarmSubproblems = 3,
  kFarmWorkspace = 4
};

/// What a worker does next (rank 0's word): serve a farm of a kind (with its payload), or exit
/// with a code.
struct Order {
  enum Kind { Farm, Exit } kind = Exit;
  int code = 0;
  int what = kFarmSweep;
  Bytes payload;
};
/// Rank 0: tells every worker to serve a farm of kind `what` (before farm()); `payload` goes
/// with the order (the design points of a kFarmDesignPoints farm, the subproblems of a
/// kFarmSubproblems farm).
void order_farm(int what = kFarmSweep, const Bytes& payload = {});
/// Rank 0: tells every worker to exit with `code` (once; later calls do nothing).
void order_exit(int code);
/// A worker: waits for rank 0's next order.
Order next_order();

/// Messages and bytes rank 0 sent and received in farms so far (the README's estimate of the
/// scaling uses them).
struct Traffic {
  std::uint64_t tasks = 0, task_bytes = 0, results = 0, result_bytes = 0;
};
Traffic traffic();

}  // namespace spm::studies::cluster
