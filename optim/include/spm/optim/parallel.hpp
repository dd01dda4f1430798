// The project's parallel loops: TBB task arenas and parallel_for, in one place.
//
// Under ThreadSanitizer the same loop bodies run on std::threads instead: Debian's libtbb is not
// instrumented, so TSan cannot see the synchronization of TBB's fork and join and would report
// every loop as a race. std::thread's start and join are synchronization TSan understands, so a
// TSan build checks the sharing in the project's own code (what runs concurrently and what it
// touches), which is what it is for. Results do not depend on the backend: every loop's
// iterations are independent and written to their own slots.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#if defined(__SANITIZE_THREAD__)
#define SPM_PARALLEL_STD_THREADS 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define SPM_PARALLEL_STD_THREADS 1
#endif
#endif

#ifndef SPM_PARALLEL_STD_THREADS
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/info.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/task_arena.h>
#endif

namespace spm::par {

#ifdef SPM_PARALLEL_STD_THREADS
inline thread_local int arena_threads = 0;  ///< the enclosing arena's size (0: all cores)
#endif

/// The number of cores (TBB's default concurrency).
inline int default_concurrency() {
#ifdef SPM_PARALLEL_STD_THREADS
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
#else
  return tbb::info::default_concurrency();
#endif
}

/// Runs f() in an arena of `threads` workers (<= 0: all cores): loops inside use at most those.
template <class F>
void in_arena(int threads, F&& f) {
  if (threads <= 0) threads = default_concurrency();
#ifdef SPM_PARALLEL_STD_THREADS
  const int outer = arena_threads;
  arena_threads = threads;
  try {
    f();
  } catch (...) {
    arena_threads = outer;
    throw;
  }
  arena_threads = outer;
#else
  tbb::task_arena arena(threads);
  arena.execute(f);
#endif
}

/// f(k) for every k in [0, n), in parallel in the current arena, `grain` iterations at least
/// per task. The first exception thrown is rethrown after every started iteration ended.
/// `isolate`: a thread waiting for this loop runs no task from outside it (TBB isolation; the
/// NLopt random state of a thread must not be disturbed by another solve's task).
template <class F>
void for_each(std::size_t n, F&& f, std::size_t grain = 1, bool isolate = false) {
#ifdef SPM_PARALLEL_STD_THREADS
  (void)isolate;  // std::threads take no outside work
  const int arena = arena_threads > 0 ? arena_threads : default_concurrency();
  const std::size_t chunks = (n + grain - 1) / std::max<std::size_t>(grain, 1);
  const std::size_t workers = std::min<std::size_t>(static_cast<std::size_t>(arena), chunks);
  if (workers <= 1) {
    for (std::size_t k = 0; k < n; ++k) f(k);
    return;
  }
  std::atomic<std::size_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&] {
    arena_threads = 1;  // nested loops in a worker run serially, as in a one-thread arena
    for (;;) {
      const std::size_t c = next.fetch_add(1);
      if (c >= chunks) return;
      try {
        for (std::size_t k = c * grain; k < std::min(n, (c + 1) * grain); ++k) f(k);
      } catch (...) {
        std::lock_guard<std::mutex> l(error_mutex);
        if (!error) error = std::current_exception();
        next.store(chunks);
      }
    }
  };
  std::vector<std::thread> pool;
  for (std::size_t w = 1; w < workers; ++w) pool.emplace_back(work);
  const int mine = arena_threads;
  work();
  arena_threads = mine;
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
#else
  auto body = [&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, std::max<std::size_t>(grain, 1)),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t k = r.begin(); k != r.end(); ++k) f(k);
                      });
  };
  if (isolate)
    tbb::this_task_arena::isolate(body);
  else
    body();
#endif
}

}  // namespace spm::par
