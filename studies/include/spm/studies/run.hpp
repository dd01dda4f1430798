// Running a study: run_study() opens the study store and hands the study to its kind's runner
// (evaluate_study.hpp, sweep_study.hpp, optimize_study.hpp, pareto_study.hpp).
#pragma once

#include <cstddef>
#include <iosfwd>
#include <optional>
#include <string>

#include "spm/studies/config.hpp"
#include "spm/studies/store.hpp"

namespace spm::studies {

struct RunOptions {
  std::string out_dir;  ///< created if missing
  int threads = -1;     ///< -1: the config's study.threads; 0: all cores
  bool quiet = false;   ///< no terminal summary
  OutputMode mode = OutputMode::Fresh;
};

/// Refuses (StoreRefused) a study whose config file or trajectory CSV is one of the files a run
/// in `dir` writes, replaces or deletes (check_inputs_outside_outputs). Call it before anything
/// in `dir` is written or deleted (before prepare_output_dir and check_output_folder).
void check_study_inputs(const StudyConfig& cfg, const std::string& dir);

/// The disk space a study's streamed outputs take, about, and what they are.
struct OutputEstimate {
  double bytes = 0;
  std::string what;
};
/// sweep.csv's bytes per point and study.sqlite's per stored evaluation, a little above what
/// they take (502 and 704 on a 1,000,000-point sweep with a workspace; rows of infeasible
/// designs are shorter).
inline constexpr double kSweepCsvBytesPerPoint = 600;
inline constexpr double kStoreBytesPerPoint = 800;
/// The size of an evaluate study's timeseries.csv and of a sweep's sweep.csv and store rows
/// (`stored`: the evaluations the store holds already); nothing for the other kinds, whose
/// outputs are bounded by their budgets.
std::optional<OutputEstimate> estimate_outputs(const StudyConfig& cfg, std::size_t stored);
/// Refuses (StoreRefused) a study whose estimated outputs exceed the free space of `dir`'s
/// file system, with the estimate.
void check_disk_space(const StudyConfig& cfg, const std::string& dir, std::size_t stored);

/// Runs the study and writes its outputs into opts.out_dir, recording it in the study store
/// there; the terminal summary goes to `log`. Returns 0, or 128 + the signal that stopped it
/// (the outputs then say they are partial). Throws StoreRefused when the store cannot be used as
/// opts.mode asks or an input of the study is among its outputs (check_study_inputs),
/// std::runtime_error on an output problem. A resume or --force first removes the leftover
/// temporary files of a killed run (remove_tool_temporaries).
int run_study(const StudyConfig& cfg, const RunOptions& opts, std::ostream& log);

}  // namespace spm::studies
