// Stopping a study cleanly: SIGINT and SIGTERM request a stop that the running tasks notice at
// their next evaluation; the study then writes its partial outputs and exits 128 + the signal
// (130, 143). A second signal ends the process at once (the store stays consistent).
// SIGPIPE is ignored: a closed terminal pipe (`spmopt run ... | head -1`) makes the writes to it
// fail (EPIPE) and the terminal lines are lost, while the study goes on and finishes.
#pragma once

#include <atomic>

namespace spm::studies {

/// Installs the handlers for SIGINT and SIGTERM.
void install_stop_handlers();
/// Ignores SIGPIPE (at startup): a write to a closed pipe fails with EPIPE instead of killing
/// the process; the stream written to then stays failed and takes no more output.
void ignore_broken_pipe();
/// 0, or the signal that requested the stop.
int stop_signal();
/// The flag stop_signal() reads, for core's cancellation hook (EvalOptions::stop).
const std::atomic<int>& stop_flag();
/// Requests a stop as signal `sig` would (tests).
void request_stop(int sig);
/// "SIGINT", "SIGTERM", or "signal N".
const char* signal_name(int sig);

}  // namespace spm::studies
