#include "spm/studies/cluster.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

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

#ifndef SPM_HAVE_MPI

Session::Session(int&, char**&) {}
Session::~Session() = default;
int rank() { return 0; }
int size() { return 1; }
void order_farm(int, const std::vector<double>&) {}
void order_exit(int) {}
Order next_order() { return {}; }
void serve_farm(const Evaluate&) {}

#else

namespace {
bool g_active = false;        // MPI initialized by Session
bool g_exit_ordered = false;  // order_exit() called
int g_rank = 0, g_size = 1;

/// How long a worker waits between two looks for rank 0's next order.
constexpr std::chrono::microseconds kOrderPoll{200};
constexpr int kOrderTag = 11, kTaskTag = 12, kResultTag = 13, kEndTag = 14;
/// Chunks a worker holds at once: one it evaluates, the next ones waiting, so that a worker
/// never waits for rank 0 (which answers between its own chunks).
constexpr int kHeldChunks = 2;

void check(int rc, const char* what) {
  if (rc != MPI_SUCCESS) throw std::runtime_error(std::string("MPI: ") + what + " failed");
}

// A byte buffer written and read in order (both ends run this tool on the same architecture:
// mpirun starts one executable).
struct Writer {
  std::vector<char> b;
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
  const std::vector<char>& b;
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

void order_farm(int what, const std::vector<double>& payload) {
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

  void start(const Evaluate& evaluate, Indices idx) {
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
  /// The chunk's evaluations (rethrows its exception).
  std::vector<optim::PointEval> take() {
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
      std::vector<optim::PointEval> out;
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
  const Evaluate* evaluate_ = nullptr;
  std::vector<optim::PointEval> out_;
  std::exception_ptr error_;
  bool running_ = false, done_ = false, quit_ = false;
  std::chrono::steady_clock::time_point started_;
  std::chrono::microseconds last_{kPoll * 8};
  std::thread thread_;  // last: started once the members it uses are
};

}  // namespace

void serve_farm(const Evaluate& evaluate) {
  std::deque<Indices> tasks;
  std::deque<std::pair<MPI_Request, std::vector<char> > > sending;  // each buffer until sent
  Background job;
  bool ended = false;
  while (true) {
    bool moved = false;
    int flag = 1;
    while (!ended && flag) {  // the tasks (and the end) rank 0 sent
      MPI_Status st;
      check(PMPI_Iprobe(0, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st), "MPI_Iprobe");
      if (!flag) break;
      moved = true;
      if (st.MPI_TAG == kEndTag) {
        check(PMPI_Recv(nullptr, 0, MPI_BYTE, 0, kEndTag, MPI_COMM_WORLD, MPI_STATUS_IGNORE),
              "MPI_Recv");
        ended = true;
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
      job.start(evaluate, std::move(tasks.front()));
      tasks.pop_front();
      moved = true;
    }
    if (job.ready(moved ? std::chrono::microseconds(0) : job.poll())) {
      std::vector<char> out = pack_results(job.indices(), job.take());
      sending.emplace_back(MPI_Request{}, std::move(out));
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

void farm(const std::function<bool(Indices&)>& next, const Evaluate& evaluate,
          const std::function<void(std::uint64_t, optim::PointEval&&)>& record,
          const std::function<bool()>& stop) {
  Indices mine;
#ifdef SPM_HAVE_MPI
  if (g_size > 1) {
    int out = 0;  // chunks handed out and not yet back
    bool stopped = false;
    std::exception_ptr error;
    auto fail = [&] {
      if (!error) error = std::current_exception();
    };
    auto hand_out = [&](int w) {
      Indices idx;
      if (stopped || error || !next(idx)) return;
      const std::vector<char> b = pack_indices(idx);
      check(PMPI_Send(b.data(), static_cast<int>(b.size()), MPI_BYTE, w, kTaskTag, MPI_COMM_WORLD),
            "MPI_Send");
      ++g_traffic.tasks;
      g_traffic.task_bytes += b.size();
      ++out;
    };
    try {
      for (int w = 1; w < g_size; ++w)
        for (int k = 0; k < kHeldChunks; ++k) hand_out(w);
    } catch (...) {
      fail();
    }
    Background job;  // rank 0's own chunk
    while (true) {
      bool moved = false;
      int flag = 1;
      while (flag) {  // the workers' chunks back: recorded, and another one out
        MPI_Status st;
        check(PMPI_Iprobe(MPI_ANY_SOURCE, kResultTag, MPI_COMM_WORLD, &flag, &st), "MPI_Iprobe");
        if (!flag) break;
        moved = true;
        int from = 0;
        const std::vector<char> b = recv_bytes(MPI_ANY_SOURCE, kResultTag, &from);
        ++g_traffic.results;
        g_traffic.result_bytes += b.size();
        --out;
        try {
          if (!error) unpack_results(b, record);
          if (!error && !stopped && stop()) stopped = true;
          hand_out(from);
        } catch (...) {
          fail();
        }
      }
      try {
        if (!error && !stopped && stop()) stopped = true;
        if (!job.running() && !error && !stopped && next(mine)) {
          job.start(evaluate, mine);
          moved = true;
        }
        if (job.ready(moved ? std::chrono::microseconds(0) : job.poll())) {
          std::vector<optim::PointEval> ps = job.take();
          if (!error)
            for (std::size_t k = 0; k < ps.size(); ++k) record(job.indices()[k], std::move(ps[k]));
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
  while (!stop() && next(mine)) {
    std::vector<optim::PointEval> ps = evaluate(mine);
    for (std::size_t k = 0; k < mine.size(); ++k) record(mine[k], std::move(ps[k]));
  }
}

}  // namespace spm::studies::cluster
