// The spmopt command: run or validate a study config.
//   spmopt run CONFIG.json [--out DIR] [--threads N] [--quiet] [--resume | --force]
//   spmopt validate CONFIG.json
// Exit codes: 0 success, 2 bad config or command line (or an output folder that cannot be
// written or holds another study), 1 internal error, 3 outputs incomplete (a plot failed; the
// report and the summary say which and why), 130 / 143 stopped by SIGINT / SIGTERM (the outputs
// are then partial and the study store can be resumed).
#include <CLI/CLI.hpp>
#include <exception>
#include <filesystem>
#include <iostream>
#include <memory>

#include "input_file.hpp"
#include "spm/studies/cluster.hpp"
#include "spm/studies/compare.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/design_source.hpp"
#include "spm/studies/evaluate_study.hpp"
#include "spm/studies/export_design.hpp"
#include "spm/studies/optimize_study.hpp"
#include "spm/studies/output.hpp"
#include "spm/studies/pareto_study.hpp"
#include "spm/studies/run.hpp"
#include "spm/studies/signals.hpp"
#include "spm/studies/store.hpp"
#include "spm/studies/sweep_study.hpp"

namespace {

using spm::studies::input::printable;
using spm::studies::input::truncated;

int report_config_error(const spm::studies::ConfigError& e) {
  std::cerr << "spmopt: invalid config " << printable(e.file()) << " (" << e.issues().size()
            << (e.issues().size() == 1 ? " problem" : " problems") << "):\n";
  // a key of any length can be in a path: both parts cut, so a message stays a few lines
  for (const auto& i : e.issues())
    std::cerr << "  " << printable(truncated(i.path.empty() ? "(document)" : i.path, 300)) << ": "
              << printable(truncated(i.message, 2000)) << "\n";
  return 2;
}

/// A message of several lines with each line printable() (the line breaks kept).
std::string printable_lines(const std::string& s) {
  std::string out;
  std::size_t b = 0;
  while (true) {
    const std::size_t e = s.find('\n', b);
    out += printable(s.substr(b, e == std::string::npos ? std::string::npos : e - b));
    if (e == std::string::npos) break;
    out += '\n';
    b = e + 1;
  }
  return out;
}

/// "", or why `out` (the --out folder) is refused: its name, made absolute, must be UTF-8 as it
/// is written into the result files' JSON.
std::string out_dir_error(const std::string& out) {
  std::error_code ec;
  const std::string abs = std::filesystem::absolute(out, ec).string();
  if (spm::studies::input::valid_utf8(out) && (ec || spm::studies::input::valid_utf8(abs)))
    return "";
  return "the output folder " + printable(ec ? out : abs) +
         " is not valid UTF-8 (its name is written into the result files): choose another "
         "--out";
}

}  // namespace

/// A worker rank of an MPI job: serves rank 0's farms until rank 0 says the study ended, and
/// exits with rank 0's exit code (rank 0 reads and checks the config, prints every message and
/// writes every output; a worker writes nothing). The config is read here too, when rank 0
/// hands out the first chunk: rank 0 refused it before otherwise.
int worker_main(bool parsed, const std::string& config, int threads, const std::string& design) {
  namespace cl = spm::studies::cluster;
  std::optional<spm::studies::StudyConfig> cfg;
  std::unique_ptr<spm::studies::SweepWorker> sweep;
  std::unique_ptr<spm::studies::DesignPointsWorker> points;
  std::unique_ptr<spm::studies::SubproblemWorker> subproblems;
  std::unique_ptr<spm::studies::OptimizeWorker> starts;
  std::unique_ptr<spm::studies::EvaluateWorker> workspace;
  spm::studies::install_stop_handlers();
  while (true) {
    const cl::Order o = cl::next_order();
    if (o.kind == cl::Order::Exit) return o.code;
    try {
      if (!parsed) throw std::runtime_error("the command line was refused");
      if (!cfg) cfg.emplace(spm::studies::load_config_with_design(config, design));
      const int t = threads >= 0 ? threads : cfg->threads;  // --threads is per rank
      if (o.what == cl::kFarmDesignPoints) {
        if (!points) points = std::make_unique<spm::studies::DesignPointsWorker>(*cfg, t);
        points->serve(o.payload);
      } else if (o.what == cl::kFarmSubproblems) {
        if (!subproblems) subproblems = std::make_unique<spm::studies::SubproblemWorker>(*cfg, t);
        subproblems->serve(o.payload);
      } else if (o.what == cl::kFarmWorkspace) {
        if (!workspace) workspace = std::make_unique<spm::studies::EvaluateWorker>(*cfg, t);
        workspace->serve();
      } else if (o.what == cl::kFarmStarts) {
        if (!starts) starts = std::make_unique<spm::studies::OptimizeWorker>(*cfg, t);
        starts->serve(o.payload);
      } else {
        if (!sweep) sweep = std::make_unique<spm::studies::SweepWorker>(*cfg, t);
        sweep->serve();
      }
    } catch (const std::exception& e) {  // rank 0 read the same config: a fault of this rank
      std::cerr << "spmopt: rank " << cl::rank() << ": " << printable_lines(e.what()) << "\n";
      return 1;  // mpirun ends the job (a rank that exits early)
    }
  }
}

int root_main(int argc, char** argv);

int main(int argc, char** argv) {
  spm::studies::cluster::Session mpi(argc, argv);
  const int rc = root_main(argc, argv);
  spm::studies::cluster::order_exit(rc);  // rank 0 (a worker returns from root_main below)
  return rc;
}

int root_main(int argc, char** argv) {
  namespace cl = spm::studies::cluster;
  spm::studies::ignore_broken_pipe();  // a closed stdout fails writes (EPIPE), kills nothing
  CLI::App app{"spmopt " SPM_VERSION
               ": inverse dynamics and design studies of spherical 3-RRR parallel manipulators"};
  app.set_version_flag("--version", std::string("spmopt ") + SPM_VERSION);
  app.require_subcommand(1);
  std::string config, out, design;
  std::vector<std::string> sources;
  int threads = -1;
  bool quiet = false, resume = false, force = false;
  CLI::App* run =
      app.add_subcommand("run", "run the study a config describes and write its outputs");
  run->add_option("config", config, "study config (JSON)")->required();
  run->add_option("--out", out, "output folder (default: out/<study name>/)");
  run->add_option("--threads", threads,
                  "worker threads (0: all cores; default: the config's study.threads)")
      ->check(CLI::Range(0, 512));
  run->add_flag("--quiet", quiet, "no terminal summary");
  run->add_option("--design", design,
                  "the design block from a file instead of the config's: result.json (an optimize "
                  "study's best), front.json:ROW or front.csv:ROW (a front design, rows from 0 "
                  "as the report's #), or a JSON file with a design block");
  CLI::Option* resume_opt = run->add_flag(
      "--resume", resume,
      "continue the study stored in the output folder (study.sqlite): finished work is not done "
      "again; refused if the config changed");
  run->add_flag("--force", force,
                "replace the study in the output folder (its store and outputs are deleted)")
      ->excludes(resume_opt);
  CLI::App* validate = app.add_subcommand("validate", "check a config and exit without running");
  validate->add_option("config", config, "study config (JSON)")->required();
  CLI::App* compare = app.add_subcommand(
      "compare", "evaluate designs side by side on the config's trajectory: one report");
  compare->add_option("config", config, "study config (JSON): trajectory, workspace, options")
      ->required();
  compare
      ->add_option("designs", sources,
                   "design sources: config (the config's own), result.json, front.csv:ROW, "
                   "front.json:ROW, a JSON file with a design block")
      ->required();
  compare->add_option("--out", out, "output folder (default: out/<study name>_compare/)");
  compare->add_option("--threads", threads, "worker threads (0: all cores)")
      ->check(CLI::Range(0, 512));
  compare->add_flag("--quiet", quiet, "no terminal summary");
  CLI::App* exporter = app.add_subcommand(
      "export", "write a design's geometry for CAD: joint axes and link arcs at the home pose");
  exporter->add_option("config", config, "study config (JSON)")->required();
  exporter->add_option("--design", design, "the design instead of the config's (as run --design)");
  exporter->add_option("--out", out, "output folder (default: out/<study name>_design/)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (!cl::is_root()) return worker_main(false, config, threads, design);
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  if (!cl::is_root()) return worker_main(run->parsed(), config, threads, design);
  // Paths that cannot be written into the results are refused before any work.
  if (run->parsed()) {
    if (const std::string why = out_dir_error(out.empty() ? "out" : out); !why.empty()) {
      std::cerr << "spmopt: " << why << "\n";
      return 2;
    }
  }
  try {
    const spm::studies::StudyConfig cfg = spm::studies::load_config_with_design(config, design);
    for (const auto& w : cfg.warnings)
      std::cerr << "spmopt: warning: " << printable(w.str()) << "\n";
    if (validate->parsed()) {
      std::cout << "spmopt: " << printable(config) << " is valid ("
                << cfg.resolved["study"]["kind"].get<std::string>() << " study \"" << cfg.name
                << "\", " << cfg.trajectory.grid.size() << " samples per trajectory)\n";
      return 0;
    }
    if (compare->parsed()) {
      const std::string dir =
          out.empty() ? (std::filesystem::path("out") / (cfg.name + "_compare")).string() : out;
      if (const std::string why = out_dir_error(dir); !why.empty()) {
        std::cerr << "spmopt: " << why << "\n";
        return 2;
      }
      return spm::studies::run_compare(cfg, sources, dir, threads >= 0 ? threads : cfg.threads,
                                       quiet, std::cout);
    }
    if (exporter->parsed()) {
      const std::filesystem::path dir = out.empty()
                                            ? std::filesystem::path("out") / (cfg.name + "_design")
                                            : std::filesystem::path(out);
      if (const std::string why = out_dir_error(dir.string()); !why.empty()) {
        std::cerr << "spmopt: " << why << "\n";
        return 2;
      }
      const spm::Model model(cfg.design);
      nlohmann::json geometry;
      try {
        geometry = spm::studies::design_geometry_json(model);
      } catch (const std::runtime_error& e) {  // no root at the home pose: the design's fault
        std::cerr << "spmopt: " << cfg.name << ": " << printable_lines(e.what()) << "\n";
        return 2;
      }
      std::filesystem::create_directories(dir);
      spm::studies::write_file_atomic((dir / "design_geometry.json").string(),
                                      geometry.dump(2) + "\n");
      spm::studies::write_file_atomic((dir / "design_geometry.csv").string(),
                                      spm::studies::design_geometry_csv(model));
      std::cout << "spmopt: " << cfg.name << ": the design's geometry at the home pose in "
                << (dir / "design_geometry.json").string() << " and design_geometry.csv\n";
      return 0;
    }
    spm::studies::RunOptions opts;
    opts.out_dir = out.empty() ? (std::filesystem::path("out") / cfg.name).string() : out;
    opts.threads = threads;
    opts.quiet = quiet;
    opts.mode = resume  ? spm::studies::OutputMode::Resume
                : force ? spm::studies::OutputMode::Force
                        : spm::studies::OutputMode::Fresh;
    std::unique_ptr<spm::studies::FolderLock> lock;
    try {
      spm::studies::check_study_inputs(cfg, opts.out_dir);  // before anything is written there
      spm::studies::prepare_output_dir(opts.out_dir);
      lock = std::make_unique<spm::studies::FolderLock>(opts.out_dir);
      spm::studies::check_output_folder(opts.out_dir, opts.mode);
    } catch (const std::exception& e) {
      std::cerr << "spmopt: " << printable_lines(e.what()) << "\n";
      return 2;
    }
    spm::studies::install_stop_handlers();
    return spm::studies::run_study(cfg, opts, std::cout);
  } catch (const spm::optim::JournalError& e) {
    std::cerr << "spmopt: the study store failed, the study stopped: " << printable_lines(e.what())
              << "\n(what was committed before is intact: fix the cause, then --resume)\n";
    return 1;
  } catch (const spm::studies::StoreRefused& e) {
    std::cerr << "spmopt: " << printable_lines(e.what()) << "\n";
    return 2;
  } catch (const spm::studies::ConfigError& e) {
    return report_config_error(e);
  } catch (const std::exception& e) {
    std::cerr << "spmopt: internal error: " << printable_lines(e.what()) << "\n";
    return 1;
  }
}
