// Stopping a study cleanly: SIGINT and SIGTERM request a stop that the running tasks notice at
// their next evaluation; the study then writes its partial outputs and exits 128 + the signal
// (130, 143). A second signal ends the process at once (the store stays consistent).
#pragma once

namespace spm::studies {

/// Installs the handlers for SIGINT and SIGTERM.
void install_stop_handlers();
/// 0, or the signal that requested the stop.
int stop_signal();
/// Requests a stop as signal `sig` would (tests).
void request_stop(int sig);
/// "SIGINT", "SIGTERM", or "signal N".
const char* signal_name(int sig);

}  // namespace spm::studies
