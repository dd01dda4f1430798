// The end every study kind shares: its output files written atomically, the run closed in the
// store with its outcome, the terminal's closing lines, the exit code.
#pragma once

#include <functional>
#include <iosfwd>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "spm/studies/output.hpp"
#include "spm/studies/run.hpp"
#include "spm/studies/store.hpp"

namespace spm::studies {

/// How a study ended and what it leaves in its output folder.
struct StudyEnd {
  /// File name in the output folder -> content, written in this order. Every content is made
  /// before the first write, so that a failure to make one leaves the folder as it was.
  std::vector<std::pair<std::string, std::string>> files;
  /// Files streamed while the study ran (a long time series, a large sweep's table), complete
  /// but not yet under their names: committed before `files`, in this order, and discarded
  /// (their temporaries removed) when the study is stopped while its outputs are made.
  std::vector<std::shared_ptr<AtomicFile>> staged;
  int signal = 0;       ///< the signal that stopped the study, 0 when it completed
  std::string partial;  ///< with a signal: what the outputs lack ("PARTIAL: ..." on the terminal)
  /// On a resume, say what the store gave ("resumed: N evaluations and M solver steps taken from
  /// the store" + resumed_more).
  bool resumed_line = false;
  std::string resumed_more;
  /// The kind's own terminal lines (after the resumed and PARTIAL lines), or nothing.
  std::function<void(std::ostream&)> summary;
  bool report_line = true;  ///< end with the report's path
};

/// The exit code of a study whose evaluations completed but whose outputs did not (a plot
/// failed): the store says "outputs incomplete: N plot(s) failed", --resume writes them again.
inline constexpr int kExitOutputsIncomplete = 3;

/// "The study was stopped by SIGINT" (the start of every partial message).
std::string stopped_by(int sig);
/// The partial message of a study stopped while its outputs were made.
std::string stopped_in_outputs(int sig);

/// Writes end.files into opts.out_dir (write_file_atomic), closes the store's run as "complete"
/// or "interrupted by <signal>", prints the closing lines unless opts.quiet, and returns the exit
/// code: 0, or 128 + the signal.
/// A stop requested after the evaluations (end.signal 0, stop_signal() set: while the outputs
/// were made) ends the run as stopped: only the JSON files (with "partial", "interrupted_by" and
/// "partial_reason") and report.html (marked partial) are written. Plots that failed
/// (take_plot_failures) go into every JSON file as "plot_failures", are named on stderr, close
/// the run as "outputs incomplete: ..." and make the exit code kExitOutputsIncomplete.
int finish_study(StudyStore& store, const RunOptions& opts, const StudyEnd& end, std::ostream& log);

}  // namespace spm::studies
