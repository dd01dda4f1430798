#include "spm/studies/run.hpp"

#include <ostream>

#include "spm/studies/evaluate_study.hpp"
#include "spm/studies/optimize_study.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/pareto_study.hpp"
#include "spm/studies/sweep_study.hpp"

namespace spm::studies {

void check_study_inputs(const StudyConfig& cfg, const std::string& dir) {
  std::vector<StudyInput> inputs = {{"config", cfg.config_path}};
  if (cfg.trajectory.kind != TrajectoryConfig::Kind::Harmonic)
    inputs.push_back({"trajectory CSV", cfg.trajectory.csv_file});
  try {
    check_inputs_outside_outputs(dir, inputs);
  } catch (const std::runtime_error& e) {
    throw StoreRefused(e.what());
  }
}

std::optional<OutputEstimate> estimate_outputs(const StudyConfig& cfg, std::size_t stored) {
  if (cfg.kind == StudyKind::Evaluate) {
    const std::size_t n = cfg.trajectory.grid.size();
    return OutputEstimate{kTimeseriesBytesPerSample * static_cast<double>(n),
                          "timeseries.csv of " + plural(n, "sample") + " at about " +
                              fmtg(kTimeseriesBytesPerSample, 3) + " bytes each"};
  }
  if (cfg.kind == StudyKind::Sweep) {
    std::size_t n = 1;
    for (const auto& ax : cfg.sweep) n *= static_cast<std::size_t>(ax.steps);
    const std::size_t todo = n > stored ? n - stored : 0;
    return OutputEstimate{kSweepCsvBytesPerPoint * static_cast<double>(n) +
                              kStoreBytesPerPoint * static_cast<double>(todo),
                          "sweep.csv of " + plural(n, "point") + " at about " +
                              fmtg(kSweepCsvBytesPerPoint, 3) + " bytes each, and " +
                              plural(todo, "new row") + " of study.sqlite at about " +
                              fmtg(kStoreBytesPerPoint, 3) + " bytes each"};
  }
  return std::nullopt;
}

void check_disk_space(const StudyConfig& cfg, const std::string& dir, std::size_t stored) {
  const auto est = estimate_outputs(cfg, stored);
  if (!est) return;
  const double free = static_cast<double>(free_disk_bytes(dir));
  if (est->bytes > free)
    throw StoreRefused("not enough disk space for the study's outputs: they need about " +
                       human_bytes(est->bytes) + " (" + est->what + "), the file system of " + dir +
                       " has " + human_bytes(free) +
                       " free; free some space, choose another --out, or make the study smaller");
}

int run_study(const StudyConfig& cfg, const RunOptions& opts, std::ostream& log) {
  check_study_inputs(cfg, opts.out_dir);
  if (opts.mode != OutputMode::Fresh) {
    try {
      remove_tool_temporaries(opts.out_dir);
    } catch (const std::runtime_error& e) {
      throw StoreRefused(e.what());
    }
  }
  std::vector<std::string> keys;
  if (cfg.optimize)
    for (const auto& v : cfg.optimize->variables) keys.push_back(v.key);
  if (cfg.pareto)
    for (const auto& v : cfg.pareto->variables) keys.push_back(v.key);
  for (const auto& ax : cfg.sweep) keys.push_back(ax.key);
  // The disk must hold the streamed outputs, checked before the store is opened (a refused
  // study records no run): a resumed sweep counts the points its store holds already.
  const bool resume = opts.mode == OutputMode::Resume;
  check_disk_space(
      cfg, opts.out_dir,
      resume && cfg.kind == StudyKind::Sweep ? stored_evaluations(opts.out_dir, "sweep") : 0);
  // A sweep's evaluations are many and each is looked up once: the store keeps none in memory.
  StudyStore store(opts.out_dir, cfg, keys, resume, cfg.kind != StudyKind::Sweep);
  if (!opts.quiet && opts.mode == OutputMode::Resume && !store.resumed())
    log << "spmopt: nothing to resume in " << opts.out_dir << ": starting the study\n";
  if (!opts.quiet && store.resumed())
    log << "spmopt: resuming the study in " << opts.out_dir << " (run " << store.run_number()
        << "): " << store.stored_at_open() << " evaluations and " << store.tasks_at_open()
        << " finished tasks stored\n";
  switch (cfg.kind) {
    case StudyKind::Optimize:
      return run_optimize_study(cfg, opts, store, log);
    case StudyKind::Pareto:
      return run_pareto_study(cfg, opts, store, log);
    case StudyKind::Evaluate:
      return run_evaluate_study(cfg, opts, store, log);
    case StudyKind::Sweep:
      break;
  }
  return run_sweep_study(cfg, opts, store, log);
}

}  // namespace spm::studies
