#include "spm/studies/cluster.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

#include "spm/studies/signals.hpp"
#include "spm/studies/store_codec.hpp"

#ifdef SPM_HAVE_MPI
// Every MPI call here is by its profiling name (PMPI_*, the same functions): Debian's sequential
// MUMPS, which Ipopt links, defines stubs named MPI_Init, MPI_Comm_rank and MPI_Finalize that
// come first in the process's symbol lookup (MPI_Comm_rank then says rank 0 on every rank).
// Ipopt's MUMPS keeps its stubs; the tool's own calls reach Open MPI.
#include <mpi.h>

#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>
#endif

namespace spm::studies::cluster {

namespace {
Traffic g_traffic;
}  // namespace

Traffic traffic() { return g_traffic; }

std::function<bool(Indices&)> in_chunks(std::size_t n, std::size_t chunk) {
  return
      [n, chunk = std::max<std::size_t>(1, chunk), cursor = std::size_t{0}](Indices& idx) mutable {
        idx.clear();
        while (idx.size() < chunk && cursor < n) idx.push_back(cursor++);
        return !idx.empty();
      };
}

bool WorkerStop::stop_requested() const { return stop_ordered() || stop_signal() != 0; }

namespace {
std::vector<char> pack_indices(const Indices& idx) {
  Writer w;
  w.put_vector(idx);
  return std::move(w.b);
}
Indices unpack_indices(const std::vector<char>& b) {
  Reader r{b};
  Indices idx;
  r.get_vector(idx);
  return idx;
}

std::vector<char> pack_results(const Indices& idx, const std::vector<optim::PointEval>& ps) {
  if (ps.size() != idx.size()) throw std::logic_error("a chunk's evaluations do not match it");
  Writer w;
  w.put(static_cast<std::uint64_t>(idx.size()));
  for (std::size_t k = 0; k < idx.size(); ++k) {
    const optim::PointEval& p = ps[k];
    w.put(idx[k]);
    w.put(p.seconds);
    w.put_vector(p.fault);
    w.put_vector(codec::encode(p));
  }
  return std::move(w.b);
}

template <class F>
void unpack_results(const std::vector<char>& b, F&& record) {
  static const codec::Layout layout;  // the tool's own columns: both ends are this tool
  Reader r{b};
  const auto n = r.get<std::uint64_t>();
  for (std::uint64_t k = 0; k < n; ++k) {
    optim::PointEval p;
    const auto idx = r.get<std::uint64_t>();
    p.seconds = r.get<double>();
    r.get_vector(p.fault);
    std::vector<double> m;
    r.get_vector(m);
    if (!layout.decode(m, p)) throw std::runtime_error("MPI: a worker's evaluation is unreadable");
    record(idx, std::move(p));
  }
}

}  // namespace

void put_writes(Writer& w, const optim::JournalWrites& writes) {
  w.put(static_cast<std::uint64_t>(writes.evaluations.size()));
  for (const auto& e : writes.evaluations) {
    w.put_vector(e.task);
    w.put(static_cast<std::uint64_t>(e.seq));
    w.put_vector(e.p.x);
    w.put(e.p.seconds);
    w.put_vector(e.p.fault);
    w.put_vector(codec::encode(e.p));
    // The problem's part too, as the task's journal recorded it (the store's feasible and
    // objective columns): a worker's rows are the single process's.
    w.put(e.p.objective);
    w.put(static_cast<std::uint8_t>(e.p.feasible));
    w.put(e.p.violation);
    w.put(e.p.bound_violation);
    w.put_vector(e.p.constraints);
    w.put_vector(e.p.lin_values);
    w.put_vector(e.p.linear);
  }
  w.put(static_cast<std::uint64_t>(writes.kept.size()));
  for (const auto& k : writes.kept) {
    w.put_vector(k.task);
    w.put_vector(k.what);
    w.put_vector(k.z);
    w.put_vector(k.values);
  }
  w.put(static_cast<std::uint64_t>(writes.finished.size()));
  for (const auto& f : writes.finished) {
    const optim::TaskRecord& r = f.record;
    w.put_vector(f.task);
    w.put(r.seed);
    w.put_vector(r.x_start);
    w.put_vector(r.x_end);
    w.put_vector(r.z_end);
    w.put(r.f);
    w.put_vector(r.status);
    w.put_vector(r.used);
    w.put_vector(r.error);
    w.put(static_cast<std::uint8_t>(r.success));
    w.put(static_cast<std::uint8_t>(r.failed));
    w.put(static_cast<std::int32_t>(r.evals));
    w.put(static_cast<std::int32_t>(r.gradient_evals));
    w.put(r.seconds);
    w.put(static_cast<std::uint64_t>(r.evaluations));
  }
}

optim::JournalWrites get_writes(Reader& r) {
  static const codec::Layout layout;  // the tool's own columns: both ends are this tool
  optim::JournalWrites out;
  const auto ne = r.get<std::uint64_t>();
  for (std::uint64_t k = 0; k < ne; ++k) {
    optim::JournalWrites::Evaluation e;
    r.get_vector(e.task);
    e.seq = static_cast<std::size_t>(r.get<std::uint64_t>());
    r.get_vector(e.p.x);
    e.p.seconds = r.get<double>();
    r.get_vector(e.p.fault);
    std::vector<double> m;
    r.get_vector(m);
    if (!layout.decode(m, e.p))
      throw std::runtime_error("MPI: a worker's evaluation is unreadable");
    e.p.objective = r.get<double>();
    e.p.feasible = r.get<std::uint8_t>() != 0;
    e.p.violation = r.get<double>();
    e.p.bound_violation = r.get<double>();
    r.get_vector(e.p.constraints);
    r.get_vector(e.p.lin_values);
    r.get_vector(e.p.linear);
    out.evaluations.push_back(std::move(e));
  }
  const auto nk = r.get<std::uint64_t>();
  for (std::uint64_t k = 0; k < nk; ++k) {
    optim::JournalWrites::Kept e;
    r.get_vector(e.task);
    r.get_vector(e.what);
    r.get_vector(e.z);
    r.get_vector(e.values);
    out.kept.push_back(std::move(e));
  }
  const auto nf = r.get<std::uint64_t>();
  for (std::uint64_t k = 0; k < nf; ++k) {
    optim::JournalWrites::Finished f;
    optim::TaskRecord& t = f.record;
    r.get_vector(f.task);
    t.seed = r.get<std::uint64_t>();
    r.get_vector(t.x_start);
    r.get_vector(t.x_end);
    r.get_vector(t.z_end);
    t.f = r.get<double>();
    r.get_vector(t.status);
    r.get_vector(t.used);
    r.get_vector(t.error);
    t.success = r.get<std::uint8_t>() != 0;
    t.failed = r.get<std::uint8_t>() != 0;
    t.evals = r.get<std::int32_t>();
    t.gradient_evals = r.get<std::int32_t>();
    t.seconds = r.get<double>();
    t.evaluations = static_cast<std::size_t>(r.get<std::uint64_t>());
    out.finished.push_back(std::move(f));
  }
  return out;
}

Bytes pack_writes(const optim::JournalWrites& writes) {
  Writer w;
  put_writes(w, writes);
  return std::move(w.b);
}

optim::JournalWrites unpack_writes(const Bytes& b) {
  Reader r{b};
  return get_writes(r);
}

#ifndef SPM_HAVE_MPI

Session::Session(int&, char**&) {}
Session::~Session() = default;
int rank() { return 0; }
int size() { return 1; }
void order_farm(int, const Bytes&) {}
void order_exit(int) {}
Order next_order() { return {}; }
void serve_tasks(const RunChunk&) {}
bool stop_ordered() { return false; }

#else

namespace {
bool g_active = false;        // MPI initialized by Session
bool g_exit_ordered = false;  // order_exit() called
int g_rank = 0, g_size = 1;

/// How long a worker waits between two looks for rank 0's next order.
constexpr std::chrono::microseconds kOrderPoll{200};
constexpr int kOrderTag = 11, kTaskTag = 12, kResultTag = 13, kEndTag = 14, kStopTag = 15;
std::atomic<bool> g_stop_ordered{false};  // a worker: rank 0 stopped the farm it serves
/// Chunks a worker holds at once: one it evaluates, the next ones waiting, so that a worker
/// never waits for rank 0 (which answers between its own chunks).
constexpr int kHeldChunks = 2;

void check(int rc, const char* what) {
  if (rc != MPI_SUCCESS) throw std::runtime_error(std::string("MPI: ") + what + " failed");
}

std::vector<char> recv_bytes(int source, int tag, int* from = nullptr) {
  MPI_Status st;
  check(PMPI_Probe(source, tag, MPI_COMM_WORLD, &st), "MPI_Probe");
  int n = 0;
  check(PMPI_Get_count(&st, MPI_BYTE, &n), "MPI_Get_count");
  std::vector<char> b(static_cast<std::size_t>(n));
  check(PMPI_Recv(b.data(), n, MPI_BYTE, st.MPI_SOURCE, st.MPI_TAG, MPI_COMM_WORLD,
                  MPI_STATUS_IGNORE),
        "MPI_Recv");
  if (from) *from = st.MPI_SOURCE;
  return b;
}

void send_order(const Order& o) {
  Writer w;
  w.put(static_cast<std::int32_t>(o.kind == Order::Farm ? 1 : 0));
  w.put(static_cast<std::int32_t>(o.code));
  w.put(static_cast<std::int32_t>(o.what));
  w.put_vector(o.payload);
  for (int r = 1; r < g_size; ++r)
    check(
        PMPI_Send(w.b.data(), static_cast<int>(w.b.size()), MPI_BYTE, r, kOrderTag, MPI_COMM_WORLD),
        "MPI_Send");
}
}  // namespace

Session::Session(int& argc, char**& argv) {
  if (!std::getenv("OMPI_COMM_WORLD_SIZE") && !std::getenv("PMIX_RANK")) return;

  int provided = 0;
  check(PMPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
  g_active = true;
  PMPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
  PMPI_Comm_size(MPI_COMM_WORLD, &g_size);
}

Session::~Session() {
  if (g_active) PMPI_Finalize();
}

int rank() { return g_rank; }
int size() { return g_size; }
bool stop_ordered() { return g_stop_ordered; }

void order_farm(int what, const Bytes& payload) {
  if (g_size > 1 && g_rank == 0) send_order({Order::Farm, 0, what, payload});
}

void order_exit(int code) {
  if (g_exit_ordered || g_size <= 1 || g_rank != 0) return;
  g_exit_ordered = true;
  send_order({Order::Exit, code, kFarmSweep, {}});
}

Order next_order() {
  // Waiting (a Pareto study's other methods run on rank 0 meanwhile) without taking a core:
  // a blocking receive would spin.
  for (int flag = 0; !flag;) {
    check(PMPI_Iprobe(0, kOrderTag, MPI_COMM_WORLD, &flag, MPI_STATUS_IGNORE), "MPI_Iprobe");
    if (!flag) std::this_thread::sleep_for(kOrderPoll);
  }
  const std::vector<char> b = recv_bytes(0, kOrderTag);
  Reader r{b};
  Order o;
  o.kind = r.get<std::int32_t>() == 1 ? Order::Farm : Order::Exit;
  o.code = r.get<std::int32_t>();
  o.what = r.get<std::int32_t>();
  r.get_vector(o.payload);
  return o;
}

namespace {
/// How long a rank with nothing to compute waits between two looks at its messages (it takes
/// no core from the thread that computes).
constexpr std::chrono::microseconds kIdlePoll{50};
/// How long a rank waits for its chunk between two looks at its messages.
/// (1 ms: measured on the 60 x 60 sweep, 2 ranks x 1 thread: 0.1 ms costs 12% of the time in
/// wake-ups, 3 ms leaves ranks waiting for chunks.)
constexpr std::chrono::microseconds kPoll{1000};

/// A chunk evaluated on a thread of its own while the calling (MPI) thread keeps the messages
/// moving: a large message goes out only as both ends call MPI (Open MPI's rendezvous), so a
/// rank that computed on its MPI thread would hold the others up by a chunk at a time.
class Background {
 public:
  Background() : thread_([this] { loop(); }) {}
  ~Background() {
    {
      std::lock_guard<std::mutex> l(m_);
      quit_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  Background(const Background&) = delete;
  Background& operator=(const Background&) = delete;

  void start(const RunChunk& evaluate, Indices idx) {
    started_ = std::chrono::steady_clock::now();
    {
      std::lock_guard<std::mutex> l(m_);
      idx_ = std::move(idx);
      evaluate_ = &evaluate;
      running_ = true;
      done_ = false;
    }
    cv_.notify_all();
  }
  bool running() const { return running_; }
  /// Whether the chunk is done (then take() returns it), waiting at most `wait` (also when
  /// none runs: the caller waits for messages then).
  bool ready(std::chrono::microseconds wait) {
    std::unique_lock<std::mutex> l(m_);
    if (!running_) {  // nothing to compute: the messages are looked at again soon
      l.unlock();
      if (wait.count() > 0) std::this_thread::sleep_for(kIdlePoll);
      return false;
    }
    return done_ || done_cv_.wait_for(l, wait, [&] { return done_; });
  }
  /// The chunk's results (rethrows its exception).
  Bytes take() {
    last_ = std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() -
                                                                  started_);
    std::lock_guard<std::mutex> l(m_);
    running_ = false;
    done_ = false;
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
    return std::move(out_);
  }
  const Indices& indices() const { return idx_; }
  /// How long to wait for the chunk between two looks at the messages: an eighth of the last
  /// chunk's time, in [kIdlePoll, kPoll] (a sweep's chunks take ms, NSGA-II's about 1 ms).
  std::chrono::microseconds poll() const {
    return std::clamp<std::chrono::microseconds>(last_ / 8, kIdlePoll, kPoll);
  }

 private:
  void loop() {
    std::unique_lock<std::mutex> l(m_);
    while (true) {
      cv_.wait(l, [&] { return quit_ || (running_ && !done_); });
      if (quit_) return;
      l.unlock();
      Bytes out;
      std::exception_ptr error;
      try {
        out = (*evaluate_)(idx_);
      } catch (...) {
        error = std::current_exception();
      }
      l.lock();
      out_ = std::move(out);
      error_ = error;
      done_ = true;
      done_cv_.notify_all();
    }
  }
  std::mutex m_;
  std::condition_variable cv_, done_cv_;
  Indices idx_;
  const RunChunk* evaluate_ = nullptr;
  Bytes out_;
  std::exception_ptr error_;
  bool running_ = false, done_ = false, quit_ = false;
  std::chrono::steady_clock::time_point started_;
  std::chrono::microseconds last_{kPoll * 8};
  std::thread thread_;  // last: started once the members it uses are
};

}  // namespace

void serve_tasks(const RunChunk& run) {
  std::deque<Indices> tasks;
  std::deque<std::pair<MPI_Request, Bytes> > sending;  // each buffer until sent
  Background job;
  bool ended = false;
  g_stop_ordered = false;
  while (true) {
    bool moved = false;
    int flag = 1;
    while (!ended && flag) {  // the tasks (and the end) rank 0 sent
      MPI_Status st;
      check(PMPI_Iprobe(0, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st), "MPI_Iprobe");
      if (!flag) break;
      moved = true;
      if (st.MPI_TAG == kEndTag || st.MPI_TAG == kStopTag) {
        check(PMPI_Recv(nullptr, 0, MPI_BYTE, 0, st.MPI_TAG, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
              "MPI_Recv");
        if (st.MPI_TAG == kEndTag)
          ended = true;
        else
          g_stop_ordered = true;  // the tasks still here end Interrupted
      } else if (st.MPI_TAG == kTaskTag) {
        tasks.push_back(unpack_indices(recv_bytes(0, kTaskTag)));
      } else {
        throw std::runtime_error("MPI: unexpected message in a farm");
      }
    }
    while (!sending.empty()) {  // the results out so far
      int done = 0;
      check(PMPI_Test(&sending.front().first, &done, MPI_STATUS_IGNORE), "MPI_Test");
      if (!done) break;
      sending.pop_front();
      moved = true;
    }
    if (!job.running() && !tasks.empty()) {
      job.start(run, std::move(tasks.front()));
      tasks.pop_front();
      moved = true;
    }
    if (job.ready(moved ? std::chrono::microseconds(0) : job.poll())) {
      Bytes result;
      try {
        result = job.take();
      } catch (...) {  // the results already out are sent before this rank ends
        for (auto& [req, buf] : sending) PMPI_Wait(&req, MPI_STATUS_IGNORE);
        throw;
      }
      sending.emplace_back(MPI_Request{}, std::move(result));
      auto& [req, buf] = sending.back();
      check(PMPI_Isend(buf.data(), static_cast<int>(buf.size()), MPI_BYTE, 0, kResultTag,
                       MPI_COMM_WORLD, &req),
            "MPI_Isend");
      continue;
    }
    if (ended && tasks.empty() && !job.running()) break;
  }
  for (auto& [req, buf] : sending) check(PMPI_Wait(&req, MPI_STATUS_IGNORE), "MPI_Wait");
}

#endif

void farm_tasks(const std::function<bool(Indices&)>& next, const RunChunk& run,
                const std::function<void(const Indices&, const Bytes&)>& receive,
                const std::function<bool()>& stop, int held) {
  Indices mine;
#ifdef SPM_HAVE_MPI
  if (g_size > 1) {
    held = std::max(1, held);
    int out = 0;  // chunks handed out and not yet back
    bool stopped = false;
    std::exception_ptr error;
    auto fail = [&] {
      if (!error) error = std::current_exception();
    };
    std::vector<std::deque<Indices> > given(static_cast<std::size_t>(g_size));  // in order
    auto hand_out = [&](int w) {
      Indices idx;
      if (stopped || error || !next(idx)) return;
      const Bytes b = pack_indices(idx);
      check(PMPI_Send(b.data(), static_cast<int>(b.size()), MPI_BYTE, w, kTaskTag, MPI_COMM_WORLD),
            "MPI_Send");
      ++g_traffic.tasks;
      g_traffic.task_bytes += b.size();
      given[static_cast<std::size_t>(w)].push_back(std::move(idx));
      ++out;
    };
    // Once stopped (a stop request, an error), the workers are told so: their tasks end
    // Interrupted rather than run to their end.
    auto now_stopped = [&] {
      if (stopped) return;
      stopped = true;
      for (int w = 1; w < g_size; ++w)
        check(PMPI_Send(nullptr, 0, MPI_BYTE, w, kStopTag, MPI_COMM_WORLD), "MPI_Send");
    };
    try {
      for (int w = 1; w < g_size; ++w)
        for (int k = 0; k < held; ++k) hand_out(w);
    } catch (...) {
      fail();
    }
    Background job;  // rank 0's own chunk
    while (true) {
      bool moved = false;
      int flag = 1;
      while (flag) {  // the workers' chunks back: received, and another one out
        MPI_Status st;
        check(PMPI_Iprobe(MPI_ANY_SOURCE, kResultTag, MPI_COMM_WORLD, &flag, &st), "MPI_Iprobe");
        if (!flag) break;
        moved = true;
        int from = 0;
        const Bytes b = recv_bytes(MPI_ANY_SOURCE, kResultTag, &from);
        ++g_traffic.results;
        g_traffic.result_bytes += b.size();
        --out;
        auto& q = given[static_cast<std::size_t>(from)];
        const Indices idx = std::move(q.front());  // a worker answers in the order it was given
        q.pop_front();
        try {
          if (!error) receive(idx, b);
          if (!error && !stopped && stop()) now_stopped();
          hand_out(from);
        } catch (...) {
          fail();
        }
      }
      try {
        if (error && !stopped) now_stopped();
        if (!error && !stopped && stop()) now_stopped();
        if (!job.running() && !error && !stopped && next(mine)) {
          job.start(run, mine);
          moved = true;
        }
        if (job.ready(moved ? std::chrono::microseconds(0) : job.poll())) {
          const Bytes b = job.take();
          if (!error) receive(job.indices(), b);
          continue;
        }
      } catch (...) {
        fail();
      }
      if (!job.running() && out == 0) break;
    }
    for (int w = 1; w < g_size; ++w)
      check(PMPI_Send(nullptr, 0, MPI_BYTE, w, kEndTag, MPI_COMM_WORLD), "MPI_Send");
    if (error) std::rethrow_exception(error);
    return;
  }
#endif
  (void)held;
  while (!stop() && next(mine)) receive(mine, run(mine));
}

void farm(const std::function<bool(Indices&)>& next, const Evaluate& evaluate,
          const std::function<void(std::uint64_t, optim::PointEval&&)>& record,
          const std::function<bool()>& stop) {
  if (size() <= 1) {  // one process: the evaluations as they are, not packed
    Indices mine;
    while (!stop() && next(mine)) {
      std::vector<optim::PointEval> ps = evaluate(mine);
      for (std::size_t k = 0; k < mine.size(); ++k) record(mine[k], std::move(ps[k]));
    }
    return;
  }
  farm_tasks(
      next, [&](const Indices& idx) { return pack_results(idx, evaluate(idx)); },
      [&](const Indices&, const Bytes& b) { unpack_results(b, record); }, stop, kHeldChunks);
}

void serve_farm(const Evaluate& evaluate) {
  serve_tasks([&](const Indices& idx) { return pack_results(idx, evaluate(idx)); });
}

}  // namespace spm::studies::cluster
