#include "spm/studies/finish.hpp"

#include <filesystem>
#include <ostream>

#include "spm/studies/output.hpp"
#include "spm/studies/signals.hpp"

namespace spm::studies {

std::string stopped_by(int sig) {
  return std::string("The study was stopped by ") + signal_name(sig);
}

int finish_study(StudyStore& store, const RunOptions& opts, const StudyEnd& end,
                 std::ostream& log) {
  const std::filesystem::path out(opts.out_dir);
  for (const auto& [name, content] : end.files) write_file_atomic((out / name).string(), content);
  store.close_run(end.signal ? std::string("interrupted by ") + signal_name(end.signal)
                             : "complete");
  if (!opts.quiet) {
    if (end.resumed_line && store.resumed())
      log << "  resumed: " << store.reused() << " evaluations and " << store.replayed()
          << " solver steps taken from the store" << end.resumed_more << "\n";
    if (end.signal) log << "  PARTIAL: " << end.partial << "\n";
    if (end.summary) end.summary(log);
    if (end.report_line) log << "  report: " << (out / "report.html").string() << "\n";
  }
  return end.signal ? 128 + end.signal : 0;
}

}  // namespace spm::studies
