#include "spm/studies/report.hpp"

#include "spm/studies/html.hpp"

// What every report says of the study store; the reports of each kind are in report_evaluate.cpp,
// report_sweep.cpp, report_optimize.cpp and report_pareto.cpp.

namespace spm::studies {

std::string simd_mix_warning(const StoreView& sv) {
  if (sv.simd_isas.size() < 2) return "";
  std::string list;
  for (const auto& s : sv.simd_isas) list += (list.empty() ? "" : ", ") + s;
  return "the store was written by runs of more than one vectorized kernel (" + list +
         ": a resume on another kind of processor, or SPM_SIMD): evaluations of two kernels "
         "agree to 1e-12 relative, not to the bit; for bit-identical results run the study "
         "again with --force on one kind of processor";
}

StoreView store_view(StudyStore& store, const std::string& partial) {
  StoreView v;
  v.partial = partial;
  v.faults = store.faults();
  v.path = store.path();
  v.run = store.run_number();
  v.resumed = store.resumed();
  v.reused = store.reused();
  v.replayed = store.replayed();
  v.stored_at_open = store.stored_at_open();
  v.tasks_at_open = store.tasks_at_open();
  v.simd_isas = store.simd_isas();
  return v;
}

std::string partial_banner(const StoreView& sv) {
  if (sv.partial.empty()) return "";
  return "<p class=\"bad\"><b>PARTIAL RESULTS.</b> " + html::escape(sv.partial) +
         " Everything finished so far is in the study store; <code>spmopt run CONFIG "
         "--resume</code> "
         "continues the study without computing it again.</p>\n";
}

std::string store_section(const StoreView& sv) {
  std::string h = "<h2>Faults and infeasible evaluations</h2>\n";
  std::size_t n = 0;
  for (const auto& [reason, count] : sv.faults.by_reason) n += count;
  if (n == 0 && sv.faults.failed_tasks.empty()) {
    h += "<p>None of the " + std::to_string(sv.faults.evaluations) +
         " recorded evaluations failed or was infeasible, and no solver ended with an error.</p>\n";
  } else {
    h += "<p>Of the " + std::to_string(sv.faults.evaluations) + " recorded evaluations, " +
         std::to_string(n) +
         " could not be used, by reason (an exception or a non-finite metric is a fault; the "
         "others are designs that cannot follow the trajectory). Each is in the store with its "
         "reason; the study went on.</p>\n<table><tr><th class=\"l\">reason</th><th>"
         "evaluations</th></tr>\n";
    for (const auto& [reason, count] : sv.faults.by_reason)
      h += "<tr><td class=\"l\">" + html::escape(reason) + "</td><td>" + std::to_string(count) +
           "</td></tr>\n";
    h += "</table>\n";
    if (!sv.faults.failed_tasks.empty()) {
      h += "<p>" + std::to_string(sv.faults.failed_tasks.size()) +
           " solver run(s) ended with an error status; their starts are marked failed and never "
           "give the best design:</p>\n<table><tr><th class=\"l\">task</th><th class=\"l\">"
           "status</th><th class=\"l\">error</th></tr>\n";
      for (const auto& t : sv.faults.failed_tasks)
        h += "<tr><td class=\"l\">" + html::escape(t.task) + "</td><td class=\"l\">" +
             html::escape(t.status) + "</td><td class=\"l\">" + html::escape(t.error) +
             "</td></tr>\n";
      h += "</table>\n";
    }
  }
  h += "<h2>Study store</h2>\n<p>Every evaluation is recorded in <code>" + html::escape(sv.path) +
       "</code> (SQLite; schema in docs/STORE.md). This is run " + std::to_string(sv.run) +
       (sv.resumed
            ? ", a resume: it found " + plural(sv.stored_at_open, "evaluation") + " and " +
                  plural(sv.tasks_at_open, "finished task") + " there and took " +
                  plural(sv.reused, "evaluation") + " and " + plural(sv.replayed, "solver step") +
                  " from the store instead of computing them."
            : ".") +
       "</p>\n";
  if (const std::string w = simd_mix_warning(sv); !w.empty())
    h += "<p class=\"note\">" + html::escape(w) + "</p>\n";
  return h;
}

nlohmann::json store_json(const StoreView& sv) {
  nlohmann::json by = nlohmann::json::object();
  for (const auto& [reason, count] : sv.faults.by_reason) by[reason] = count;
  nlohmann::json failed = nlohmann::json::array();
  for (const auto& t : sv.faults.failed_tasks)
    failed.push_back({{"task", t.task}, {"status", t.status}, {"error", t.error}});
  return {
      {"faults",
       {{"evaluations_recorded", sv.faults.evaluations},
        {"by_reason", by},
        {"failed_tasks", failed}}},
      {"store",
       {{"path", sv.path},
        {"run", sv.run},
        {"resumed", sv.resumed},
        {"evaluations_reused", sv.reused},
        {"solver_steps_replayed", sv.replayed},
        {"simd_isas", sv.simd_isas},
        {"simd_warning", simd_mix_warning(sv).empty() ? nlohmann::json(nullptr)
                                                      : nlohmann::json(simd_mix_warning(sv))}}}};
}

}  // namespace spm::studies
