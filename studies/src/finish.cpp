#include "spm/studies/finish.hpp"

#include <cmath>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <ostream>

#include "spm/simd.hpp"
#include "spm/studies/cluster.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/plot.hpp"
#include "spm/studies/report.hpp"
#include "spm/studies/signals.hpp"

namespace spm::studies {

namespace {

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

/// A JSON output with `key` set to `value` (its other keys kept in their order).
std::string json_with(const std::string& content, const nlohmann::ordered_json& more) {
  nlohmann::ordered_json j = nlohmann::ordered_json::parse(content);
  for (auto it = more.begin(); it != more.end(); ++it) j[it.key()] = it.value();
  return j.dump(2) + "\n";
}

/// A report page marked partial: "(partial)" in its title and the banner under its heading.
std::string report_marked_partial(std::string html, const std::string& partial) {
  StoreView sv;
  sv.partial = partial;
  if (const auto t = html.find("</title>"); t != std::string::npos) html.insert(t, " (partial)");
  const auto h = html.find("</h1>\n");
  const std::string banner = partial_banner(sv);
  if (h != std::string::npos)
    html.insert(h + 6, banner);
  else if (const auto b = html.find("<body>"); b != std::string::npos)
    html.insert(b + 6, "\n" + banner);
  return html;
}

}  // namespace

std::string stopped_by(int sig) {
  return std::string("The study was stopped by ") + signal_name(sig);
}

std::string stopped_in_outputs(int sig) {
  return stopped_by(sig) +
         " while its outputs were made: the evaluations are complete in the study store, but the "
         "CSV files and the plots were not written.";
}

int finish_study(StudyStore& store, const RunOptions& opts, const StudyEnd& end,
                 std::ostream& log) {
  const std::filesystem::path out(opts.out_dir);
  // A stop requested after the evaluations (while the outputs were made: CSV files, reports,
  // plots) ends the run as stopped too: the JSON and the report marked partial, nothing else.
  int sig = end.signal;
  std::string partial = end.partial;
  const bool in_outputs = !sig && stop_signal() != 0;
  if (in_outputs) {
    sig = stop_signal();
    partial = stopped_in_outputs(sig);
  }
  const std::vector<std::string> plot_failures = take_plot_failures();
  nlohmann::ordered_json more = nlohmann::ordered_json::object();
  if (in_outputs) {
    more["partial"] = true;
    more["interrupted_by"] = signal_name(sig);
    more["partial_reason"] = partial;
  }
  if (!plot_failures.empty()) more["plot_failures"] = plot_failures;
  std::vector<std::pair<std::string, std::string>> files;
  // What the study cost in memory (the tool's own peak, its plotting children apart), in
  // summary.json: a study's memory is bounded whatever its size (docs/CONFIG.md, "Limits").
  nlohmann::ordered_json summary_more = more;
  summary_more["peak_memory_MB"] =
      std::round(static_cast<double>(peak_memory_bytes()) / 1e4) / 100;  // 0.01 MB
  // The vectorized kernel's instruction set the evaluations ran with (spm/simd.hpp).
  summary_more["simd_isa"] = to_string(resolve_simd_isa(SimdIsa::Auto));
  for (const auto& [name, content] : end.files) {
    if (name == "summary.json")
      files.emplace_back(name, json_with(content, summary_more));
    else if (ends_with(name, ".json") && !more.empty())
      files.emplace_back(name, json_with(content, more));
    else if (in_outputs && name == "report.html")
      files.emplace_back(name, report_marked_partial(content, partial));
    else if (!in_outputs)
      files.emplace_back(name, content);
  }
  if (!sig)  // stopped (before or while the outputs were made): the staged files are dropped
    for (const auto& f : end.staged) f->commit();
  for (const auto& [name, content] : files) write_file_atomic((out / name).string(), content);
  const bool incomplete = !sig && !plot_failures.empty();
  store.close_run(sig          ? std::string("interrupted by ") + signal_name(sig)
                  : incomplete ? "outputs incomplete: " + std::to_string(plot_failures.size()) +
                                     " plot(s) failed"
                               : std::string("complete"));
  {
    StoreView sv;
    sv.simd_isas = store.simd_isas();
    if (const std::string w = simd_mix_warning(sv); !w.empty())
      std::cerr << "spmopt: warning: " << w << "\n";
  }
  if (!plot_failures.empty()) {
    std::cerr << "spmopt: " << plot_failures.size()
              << " plot(s) failed; the report says why (summary: plot_failures):\n";
    for (const auto& f : plot_failures) std::cerr << "  " << f << "\n";
  }
  if (!opts.quiet) {
    if (end.resumed_line && store.resumed())
      log << "  resumed: " << store.reused() << " evaluations and " << store.replayed()
          << " solver steps taken from the store" << end.resumed_more << "\n";
    if (sig) log << "  PARTIAL: " << partial << "\n";
    if (end.summary && !in_outputs) end.summary(log);
    if (cluster::size() > 1) {
      const cluster::Traffic t = cluster::traffic();
      log << "  " << cluster::size() << " MPI ranks: " << t.tasks << " chunks of tasks handed out ("
          << human_bytes(static_cast<double>(t.task_bytes)) << "), " << t.results
          << " chunks of results back (" << human_bytes(static_cast<double>(t.result_bytes))
          << ")\n";
    }
    if (incomplete) log << "  INCOMPLETE: " << plot_failures.size() << " plot(s) failed\n";
    if (end.report_line) log << "  report: " << (out / "report.html").string() << "\n";
  }
  log.flush();  // a closed pipe shows here (EPIPE: SIGPIPE is ignored), not at exit
  if (!log && !opts.quiet)
    std::cerr << "spmopt: the terminal output could not be written (closed pipe?): the study "
                 "itself went on; its outputs are in "
              << out.string() << "\n";
  return sig ? 128 + sig : incomplete ? kExitOutputsIncomplete : 0;
}

}  // namespace spm::studies
