// Study configs (JSON): parsing and validation with every error naming its JSON path.
// The format is documented in docs/CONFIG.md.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "spm/evaluate.hpp"
#include "spm/model.hpp"
#include "spm/optim/design_pareto.hpp"
#include "spm/optim/design_space.hpp"
#include "spm/optim/nlp.hpp"
#include "spm/optim/problem.hpp"
#include "spm/trajectory.hpp"
#include "spm/workspace.hpp"

namespace spm::studies {

/// One problem: a JSON pointer ("/design/alpha1_deg", "" for the whole document, or
/// "FILE:LINE" for a trajectory file, "FILE" for the file as a whole) and what is wrong, with the
/// value and what was expected.
struct ConfigIssue {
  std::string path;
  std::string message;
  std::string str() const {
    return (path.empty() ? std::string("(document)") : path) + ": " + message;
  }
};

class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string file, std::vector<ConfigIssue> issues);
  const std::vector<ConfigIssue>& issues() const { return issues_; }
  const std::string& file() const { return file_; }

 private:
  std::string file_;
  std::vector<ConfigIssue> issues_;
};

enum class StudyKind { Evaluate, Sweep, Optimize, Pareto };

/// study.kind == "optimize": the problem and the solver (docs/CONFIG.md).
struct OptimizeConfig {
  std::vector<optim::Variable> variables;
  std::string objective;
  bool maximize = false;
  std::vector<optim::Bound> constraints;
  optim::SolverOptions solver;
  int starts = 1;
  std::uint64_t seed = 1;
  double constraint_tol = 1e-6;
};

/// One method of a Pareto study.
struct ParetoMethodConfig {
  std::string name;  ///< nnc, epsilon_constraint, weighted_sum, nsga2, hybrid
  int points = 21;   ///< subproblems (NSGA-II and the hybrid: the population)
  int starts_per_point = 1;
  std::optional<int> anchor_starts;  ///< each anchor's starts; default starts_per_point + 3
  std::uint64_t seed = 1;
  int generations = 50;      ///< NSGA-II (the hybrid: its exploration)
  int evaluations = 2000;    ///< the hybrid's budget (model evaluations)
  int round = 8;             ///< the hybrid's gap subproblems per round
  OptimizeConfig algorithm;  ///< the subproblems' solver (not for NSGA-II)
  nlohmann::json resolved;
  std::string path;  ///< its JSON pointer in the config ("/study/method", "/study/methods/2")
};

/// study.kind == "pareto".
struct ParetoConfig {
  std::vector<optim::Variable> variables;
  std::vector<optim::ObjectiveSpec> objectives;
  std::vector<optim::Bound> constraints;
  std::vector<ParetoMethodConfig> methods;
  std::optional<std::vector<double>> reference_point;  ///< natural units, one per objective
  /// study.reference_front: a dense front of the same problem made once with many more
  /// evaluations (a CSV file with a column per objective metric), against which each method's and
  /// the merged front's hypervolume share is reported. Its nadir padded by 10% is the reference
  /// point unless reference_point is given.
  std::string reference_front_file;                  ///< resolved path (empty: none)
  std::vector<std::vector<double>> reference_front;  ///< its points, natural units
  /// The file's "# problem_hash: H" line (problem_hash of the problem it was made for), or empty.
  std::string reference_front_hash;
  double constraint_tol = 1e-6;
  /// study.compare_without: metrics of `constraints` whose bounds a second run of the same
  /// methods drops, to report what they cost (empty: no comparison).
  std::vector<std::string> compare_without;
};

struct TrajectoryConfig {
  /// harmonic_zxz, csv (Euler angles), csv_quaternion (unit quaternions).
  enum class Kind { Harmonic, Csv, CsvQuaternion };
  Kind kind = Kind::Harmonic;
  std::array<HarmonicAngle, 3> harmonic;
  std::string csv_file;  ///< resolved path (kinds csv and csv_quaternion)
  TimeGrid grid;
};

/// One swept design key: `steps` values evenly from `from` to `to` (config units).
struct SweepAxis {
  std::string key;
  double from = 0, to = 0;
  int steps = 1;
  double value(int k) const {
    return steps == 1 ? from : from + (to - from) * static_cast<double>(k) / (steps - 1);
  }
};

struct StudyConfig {
  std::string config_path;  ///< as given
  std::string name;         ///< study.name, or the config file's stem
  StudyKind kind = StudyKind::Evaluate;
  DesignParams design;
  TrajectoryConfig trajectory;
  EvalOptions eval;
  std::optional<WorkspaceRegion> workspace;
  std::vector<SweepAxis> sweep;
  std::optional<OptimizeConfig> optimize;
  std::optional<ParetoConfig> pareto;
  int threads = 0;  ///< 0: all cores
  /// The report's "paper findings" section (an evaluate study): report.paper_findings, by
  /// default on for the paper's geometry (alpha1, alpha2, beta, gamma) on the paper's trajectory.
  bool paper_findings = false;
  /// report.clearance_width_deg: a Pareto report marks the front designs whose
  /// link_clearance_deg is below it (links of that angular width would collide), when the study
  /// does not bound the clearance itself. Default 5 deg (a 9 mm link at R = 0.1 m).
  double clearance_width_deg = 5;
  nlohmann::json resolved;  ///< the config with every default filled in, paths resolved
  /// Plausibility warnings (values that are almost always a unit mistake): shown on the
  /// terminal and recorded in the summary, never refused.
  std::vector<ConfigIssue> warnings;
};

/// The plausibility warnings as a JSON array of {"path", "message"}, for the result files.
nlohmann::json warnings_json(const StudyConfig& cfg);

/// Reads and validates `path`. Throws ConfigError listing every problem found.
StudyConfig load_config(const std::string& path);

/// Parses `text` as JSON (duplicate keys are errors) and validates it as parse_config does;
/// load_config is this over the file's bytes. Throws ConfigError for any bad input.
StudyConfig parse_config_text(const std::string& text, const std::string& config_path,
                              const std::string& base_dir);

/// Validates an already-parsed document; relative files resolve against `base_dir`.
StudyConfig parse_config(const nlohmann::json& doc, const std::string& config_path,
                         const std::string& base_dir);

/// Builds the trajectory a config describes (reads the CSV file for kinds csv and
/// csv_quaternion).
std::unique_ptr<Trajectory> make_trajectory(const TrajectoryConfig& t);

using optim::get_design_key;
using optim::numeric_design_keys;
using optim::set_design_key;
/// The design as the config's "design" block (config units).
nlohmann::json design_to_json(const DesignParams& p);
/// Sets design key `key` (a numeric design key, config units) in a design block as the config
/// writes it: payload_mass_kg is payload/mass_kg, actuator_inertia_kg_m2 all three joints.
void set_design_block_key(nlohmann::json& design, const std::string& key, double value);

/// Closest candidate to `word` within a small edit distance, or "".
std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace spm::studies
