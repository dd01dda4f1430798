// The end every study kind shares: its output files written atomically, the run closed in the
// store with its outcome, the terminal's closing lines, the exit code.
#pragma once

#include <functional>
#include <iosfwd>
#include <string>
#include <utility>
#include <vector>

#include "spm/studies/run.hpp"
#include "spm/studies/store.hpp"

namespace spm::studies {

/// How a study ended and what it leaves in its output folder.
struct StudyEnd {
  /// File name in the output folder -> content, written in this order. Every content is made
  /// before the first write, so that a failure to make one leaves the folder as it was.
  std::vector<std::pair<std::string, std::string>> files;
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

/// "The study was stopped by SIGINT" (the start of every partial message).
std::string stopped_by(int sig);

/// Writes end.files into opts.out_dir (write_file_atomic), closes the store's run as "complete"
/// or "interrupted by <signal>", prints the closing lines unless opts.quiet, and returns the exit
/// code: 0, or 128 + the signal.
int finish_study(StudyStore& store, const RunOptions& opts, const StudyEnd& end, std::ostream& log);

}  // namespace spm::studies
