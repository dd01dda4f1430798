// Config errors in process: parse_config_text on a config built from configs/, each refusal
// naming its JSON pointer with the message of the library's own rule (TimeGrid, WorkspaceRegion,
// spm::validate(DesignParams), EvalOptions validate()), mapped to the config's keys and units.
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "spm/gradient.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/store.hpp"

namespace spm::studies {
namespace {

using json = nlohmann::json;

const std::string kConfigs = SPM_CONFIGS_DIR;
constexpr double kDeg = std::numbers::pi / 180.0;

json read_config(const std::string& name) {
  std::ifstream in(kConfigs + "/" + name);
  std::stringstream s;
  s << in.rdbuf();
  return json::parse(s.str());
}

/// The issues parse_config_text reports for `text` (none: it was accepted).
std::vector<ConfigIssue> issues_of_text(const std::string& text) {
  try {
    parse_config_text(text, "in_process.json", kConfigs);
  } catch (const ConfigError& e) {
    EXPECT_FALSE(e.issues().empty());
    EXPECT_NE(std::string(e.what()).find("in_process.json: "), std::string::npos) << e.what();
    return e.issues();
  }
  return {};
}
std::vector<ConfigIssue> config_issues(const json& cfg) { return issues_of_text(cfg.dump()); }

/// The only issue, which must be at `path`.
std::string only_message_at(const std::vector<ConfigIssue>& issues, const std::string& path) {
  EXPECT_EQ(issues.size(), 1u);
  for (const auto& i : issues) {
    EXPECT_EQ(i.path, path) << i.str();
    if (i.path == path) return i.message;
  }
  return "";
}

/// Parses `cfg` in process: it must be refused with one issue, at `path`; that issue's message.
std::string message_at(const json& cfg, const std::string& path) {
  return only_message_at(config_issues(cfg), path);
}

/// The library's one issue with `field`.
FieldIssue library_issue(const std::vector<FieldIssue>& issues, const std::string& field) {
  const auto mine = spm::issues_of(issues, field);
  EXPECT_EQ(mine.size(), 1u) << field;
  return mine.empty() ? FieldIssue{} : mine.front();
}

TEST(ConfigErrors, TheBaseConfigsAreValid) {
  EXPECT_TRUE(config_issues(read_config("paper_baseline.json")).empty());
  EXPECT_TRUE(config_issues(read_config("optimize_rms_torque.json")).empty());
}

TEST(ConfigErrors, ReferenceFrontIsReadByItsObjectivesColumnsAndEachProblemNamesTheFile) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                    ("spm_reference_front_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  auto with_file = [&](const std::string& name, const std::string& text) {
    json cfg = read_config("paper_pareto.json");
    const std::string path = (dir / name).string();
    if (!text.empty()) std::ofstream(path) << text;
    cfg["study"]["reference_front"] = path;
    return std::make_pair(cfg, path);
  };
  const std::string key = "/study/reference_front";
  // The shipped one: configs/paper_pareto.json names bench/reference/paper_pareto_front.csv.
  const StudyConfig shipped =
      parse_config_text(read_config("paper_pareto.json").dump(), "in_process.json", kConfigs);
  EXPECT_GT(shipped.pareto->reference_front.size(), 1000u);
  // The shipped front was made for the default study's problem by the dense config, whose
  // problem is the same (only its methods differ): the same problem_hash, recorded in the file.
  const StudyConfig dense =
      parse_config_text(read_config("../bench/reference/paper_pareto_dense.json").dump(),
                        "in_process.json", kConfigs + "/../bench/reference");
  EXPECT_EQ(problem_hash(dense), problem_hash(shipped));
  EXPECT_EQ(shipped.pareto->reference_front_hash, problem_hash(shipped));
  // Another problem (a bound changed) has another hash.
  {
    json other = read_config("paper_pareto.json");
    other["study"]["constraints"][0]["min"] = 0.2;
    EXPECT_NE(problem_hash(parse_config_text(other.dump(), "in_process.json", kConfigs)),
              problem_hash(shipped));
  }
  // Accepted: the objectives' columns by name, in any order, other columns ignored; comment lines
  // before the header, the problem_hash among them; the line numbers count them.
  {
    const auto [cfg, path] =
        with_file("ok.csv",
                  "# made by hand\n# problem_hash: 0123456789abcdef\n"
                  "mean_inverse_cond,x,peak_torque_Nm\n0.5,a b,3.25\n0.25,c,1.5\r\n");
    const StudyConfig c = parse_config_text(cfg.dump(), "in_process.json", kConfigs);
    EXPECT_EQ(c.pareto->reference_front,
              (std::vector<std::vector<double>>{{3.25, 0.5}, {1.5, 0.25}}));
    EXPECT_EQ(c.pareto->reference_front_hash, "0123456789abcdef");
    EXPECT_EQ(c.resolved["study"]["reference_front"], path);
  }
  // Read as the trajectory files are (studies/csv_trajectory.hpp): a byte-order mark, spaces
  // around the names and numbers, blank lines and comment lines after the header are accepted.
  {
    const auto [cfg, path] = with_file("bom.csv",
                                       "\xEF\xBB\xBF peak_torque_Nm , mean_inverse_cond\n\n"
                                       " 2.5 , 0.75 \n# a note\n1e-1,0.125\n");
    const StudyConfig c = parse_config_text(cfg.dump(), "in_process.json", kConfigs);
    EXPECT_EQ(c.pareto->reference_front,
              (std::vector<std::vector<double>>{{2.5, 0.75}, {0.1, 0.125}}));
    EXPECT_TRUE(c.pareto->reference_front_hash.empty());
  }
  // Each problem names the file and the line (comment lines counted), the column and the cell.
  {
    const auto [cfg, path] = with_file(
        "num2.csv", "# problem_hash: 0\npeak_torque_Nm,mean_inverse_cond\n1,0.5\nabc,0.25\n");
    const std::string m = message_at(cfg, key);
    EXPECT_NE(m.find(path + ":4: peak_torque_Nm = 'abc' is not a number"), std::string::npos) << m;
  }
  {
    const auto [cfg, path] = with_file("absent.csv", "");
    const std::string m = message_at(cfg, key);
    EXPECT_NE(m.find(path + ": the file does not exist"), std::string::npos) << m;
  }
  {
    const auto [cfg, path] = with_file("col.csv", "peak_torque_Nm,min_cond\n1,2\n");
    const std::string m = message_at(cfg, key);
    EXPECT_NE(m.find(path + ":1: missing column(s) mean_inverse_cond"), std::string::npos) << m;
  }
  {
    const auto [cfg, path] =
        with_file("num.csv", "peak_torque_Nm,mean_inverse_cond\n1,0.5\n1,0.25,7\n");
    const std::string m = message_at(cfg, key);
    EXPECT_NE(m.find(path + ":3: expected 2 fields, got 3"), std::string::npos) << m;
  }
  {
    const auto [cfg, path] = with_file("inf.csv", "peak_torque_Nm,mean_inverse_cond\n1,inf\n");
    const std::string m = message_at(cfg, key);
    EXPECT_NE(m.find(path + ":2: mean_inverse_cond = inf is not finite"), std::string::npos) << m;
  }
  {
    const auto [cfg, path] = with_file("empty.csv", "peak_torque_Nm,mean_inverse_cond\n");
    const std::string m = message_at(cfg, key);
    EXPECT_NE(m.find(path + ":1: need at least 1 data rows, got 0"), std::string::npos) << m;
  }
  std::filesystem::remove_all(dir);
}

// ---- the time grid: TimeGrid::validate ---------------------------------------------------

TEST(ConfigErrors, GridStepLargerThanItsSpanIsTimeGridsRuleAtDtS) {
  json cfg = read_config("paper_baseline.json");
  cfg["trajectory"]["t_start_s"] = 0;
  cfg["trajectory"]["t_end_s"] = 2;
  cfg["trajectory"]["dt_s"] = 5;
  const std::string m = message_at(cfg, "/trajectory/dt_s");
  EXPECT_EQ(m, library_issue(TimeGrid{0, 2, 5}.validate(), "dt").message);
  EXPECT_EQ(m, "5 s is larger than the span [0, 2] s: the trajectory would be one sample");
}

TEST(ConfigErrors, GridEndBeforeStartNamesTheConfigsKeys) {
  json cfg = read_config("paper_baseline.json");
  cfg["trajectory"]["t_end_s"] = -1;
  const std::string m = message_at(cfg, "/trajectory/t_end_s");
  // The library names its members; the config its keys.
  EXPECT_EQ(library_issue(TimeGrid{0, -1, 0.01}.validate(), "t_end").message,
            "-1 must be greater than t_start = 0");
  EXPECT_EQ(m, "-1 must be greater than t_start_s = 0");
  // t_end_s = t_start_s is the same rule (no span), not "dt larger than the span".
  cfg["trajectory"]["t_end_s"] = 0;
  EXPECT_EQ(message_at(cfg, "/trajectory/t_end_s"), "0 must be greater than t_start_s = 0");
}

TEST(ConfigErrors, GridSampleLimitIsTimeGridsOne) {
  json cfg = read_config("paper_baseline.json");
  cfg["trajectory"]["t_end_s"] = static_cast<double>(TimeGrid::kMaxSamples);  // dt 0.01
  const std::string m = message_at(cfg, "/trajectory/dt_s");
  EXPECT_NE(m.find("samples over [t_start_s, t_end_s]; the limit is " +
                   std::to_string(TimeGrid::kMaxSamples)),
            std::string::npos)
      << m;
  EXPECT_EQ(TimeGrid::kMaxSamples, 10'000'000u);
  // The largest grid within the limit is accepted.
  cfg["trajectory"]["dt_s"] = 1;
  cfg["trajectory"]["t_end_s"] = static_cast<double>(TimeGrid::kMaxSamples - 1);
  EXPECT_TRUE(config_issues(cfg).empty());
}

TEST(ConfigErrors, GridTooFewSamplesAndNonPositiveStep) {
  json cfg = read_config("paper_baseline.json");
  cfg["trajectory"]["t_end_s"] = 0.015;
  EXPECT_EQ(message_at(cfg, "/trajectory/dt_s"),
            library_issue(TimeGrid{0, 0.015, 0.01}.validate(), "dt").message);
  cfg["trajectory"]["t_end_s"] = 6.5;
  cfg["trajectory"]["dt_s"] = 0;
  const FieldIssue lib = library_issue(TimeGrid{0, 6.5, 0}.validate(), "dt");
  ASSERT_TRUE(lib.range.has_value());
  EXPECT_EQ(message_at(cfg, "/trajectory/dt_s"), lib.message);
  EXPECT_EQ(lib.message, "0 is out of range: expected a finite number > 0 s");
}

// ---- the workspace: WorkspaceRegion::validate, in degrees --------------------------------

TEST(ConfigErrors, WorkspaceTiltOutOfRangeIsTheRegionsRangeInDegrees) {
  json cfg = read_config("paper_baseline.json");
  cfg["workspace"]["tilt_max_deg"] = 200;
  const std::string m = message_at(cfg, "/workspace/tilt_max_deg");
  WorkspaceRegion r;
  r.tilt_max = 200 * kDeg;
  const FieldIssue lib = library_issue(r.validate(), "tilt_max");
  ASSERT_TRUE(lib.range.has_value());
  EXPECT_EQ(lib.range->hi, WorkspaceRegion::kTiltRange.hi);
  EXPECT_EQ(m, out_of_range_message("200", lib.range->in_unit(kDeg), "deg"));
  EXPECT_EQ(m, "200 is out of range: expected a finite number [0, 180] deg");
  cfg["workspace"]["tilt_max_deg"] = 180;  // the closed end
  EXPECT_TRUE(config_issues(cfg).empty());
}

TEST(ConfigErrors, WorkspaceTorsionAndSamples) {
  json cfg = read_config("paper_baseline.json");
  cfg["workspace"]["torsion_deg"] = {10, -10};
  EXPECT_EQ(message_at(cfg, "/workspace/torsion_deg"), "[10, -10] must have lo <= hi");
  WorkspaceRegion r;
  r.torsion_lo = 10 * kDeg;
  r.torsion_hi = -10 * kDeg;
  const FieldIssue lib = library_issue(r.validate(), "torsion_hi");
  ASSERT_TRUE(lib.range.has_value());
  EXPECT_EQ(lib.range->lo, r.torsion_lo);
  cfg["workspace"]["torsion_deg"] = {-10, 10};
  cfg["workspace"]["samples"] = WorkspaceRegion::kMaxSamples + 1;
  r = WorkspaceRegion{};
  r.samples = WorkspaceRegion::kMaxSamples + 1;
  EXPECT_EQ(message_at(cfg, "/workspace/samples"), library_issue(r.validate(), "samples").message);
}

// ---- the design: spm::validate(DesignParams) ----------------------------------------------

TEST(ConfigErrors, DesignAngleOutOfRangeIsTheModelsRangeInDegrees) {
  json cfg = read_config("paper_baseline.json");
  cfg["design"]["gamma_deg"] = 95;
  const std::string m = message_at(cfg, "/design/gamma_deg");
  DesignParams p;
  p.gamma = 95 * kDeg;
  const FieldIssue lib = library_issue(validate(p), "gamma");
  ASSERT_TRUE(lib.range.has_value());
  EXPECT_EQ(m, out_of_range_message("95", lib.range->in_unit(kDeg), "deg"));
  EXPECT_EQ(m, "95 is out of range: expected a finite number (0, 90) deg");
}

TEST(ConfigErrors, DesignKeyInTheModelsUnitsHasTheModelsMessage) {
  json cfg = read_config("paper_baseline.json");
  cfg["design"]["proximal_density_kg_per_m"] = -1;
  const std::string m = message_at(cfg, "/design/proximal_density_kg_per_m");
  DesignParams p;
  p.rho1 = -1;
  EXPECT_EQ(m, library_issue(validate(p), "rho1").message);
  EXPECT_EQ(m, "-1 is out of range: expected a finite number > 0 kg/m");
}

TEST(ConfigErrors, DesignValueRefusedOnlyInRadiansSaysSo) {
  // 5e-324 deg is in (0, 180) but 0 rad: the model's message, after the value as written.
  json cfg = read_config("paper_baseline.json");
  cfg["design"]["alpha1_deg"] = 5e-324;
  const std::string m = message_at(cfg, "/design/alpha1_deg");
  DesignParams p;
  p.alpha1 = 0;
  EXPECT_EQ(m, "5e-324 deg in SI units: " + library_issue(validate(p), "alpha1").message);
}

TEST(ConfigErrors, WorkingModeIsTheModelsRule) {
  json cfg = read_config("paper_baseline.json");
  cfg["design"]["working_mode"] = {1, 0, 1};
  DesignParams p;
  p.mode = {1, 0, 1};
  EXPECT_EQ(message_at(cfg, "/design/working_mode/1"),
            library_issue(validate(p), "mode[1]").message);
  // Not an int at all (2^64 - 1 is not -1).
  cfg["design"]["working_mode"] = {1, 1, 18446744073709551615ull};
  EXPECT_EQ(message_at(cfg, "/design/working_mode/2"),
            "expected 1 or -1, got 18446744073709551615");
}

TEST(ConfigErrors, EveryDesignProblemInTheBlocksOrder) {
  json cfg = read_config("paper_baseline.json");
  cfg["design"]["alpha1_deg"] = 200;
  cfg["design"]["alpha2_deg"] = "90";
  cfg["design"]["radius_m"] = 0;
  cfg["design"]["bogus"] = 1;
  const auto issues = config_issues(cfg);
  std::vector<std::string> paths;
  for (const auto& i : issues) paths.push_back(i.path);
  EXPECT_EQ(paths, (std::vector<std::string>{"/design/alpha1_deg", "/design/alpha2_deg",
                                             "/design/radius_m", "/design/bogus"}));
}

// ---- the evaluation options: EvalOptions::validate ---------------------------------------

TEST(ConfigErrors, EvaluationToleranceIsEvalOptionsRule) {
  json cfg = read_config("paper_baseline.json");
  cfg["evaluation"] = {{"branch_jump_tol", 3}};
  EvalOptions o;
  o.branch_jump_tol_rad = 3;
  EXPECT_EQ(message_at(cfg, "/evaluation/branch_jump_tol"),
            library_issue(o.validate(), "branch_jump_tol_rad").message);
}

// ---- free design keys: at most kMaxDesignDirections -------------------------------------

TEST(ConfigErrors, AtMostEightDesignKeysAreFree) {
  // kMaxDesignDirections (the design duals' slots) numeric design keys can be free at once; the
  // design block's values are the start, inside the bounds.
  const std::vector<std::string>& keys = numeric_design_keys();
  ASSERT_GT(keys.size(), static_cast<std::size_t>(kMaxDesignDirections));
  json cfg = read_config("optimize_rms_torque.json");
  const DesignParams start = [] {
    DesignParams p;
    p.payload_mass = 0.5;
    p.actuator_inertia = {1e-4, 1e-4, 1e-4};
    return p;
  }();
  json vars = json::object();
  for (std::size_t j = 0; j < static_cast<std::size_t>(kMaxDesignDirections); ++j) {
    const double x = get_design_key(start, keys[j]);
    vars[keys[j]] = {x * 0.5, x * 1.5};
  }
  cfg["study"]["variables"] = vars;
  const json start_block = design_to_json(start);
  for (auto it = start_block.begin(); it != start_block.end(); ++it)
    cfg["design"][it.key()] = it.value();
  EXPECT_TRUE(config_issues(cfg).empty()) << cfg["study"]["variables"].dump();

  const std::string ninth = keys[static_cast<std::size_t>(kMaxDesignDirections)];
  const double x = get_design_key(start, ninth);
  cfg["study"]["variables"][ninth] = {x * 0.5, x * 1.5};
  EXPECT_EQ(message_at(cfg, "/study/variables"),
            "at most " + std::to_string(kMaxDesignDirections) + " design keys can be free");
  cfg["study"]["variables"].erase(ninth);

  cfg["study"]["variables"]["alpha3_deg"] = {10, 20};
  EXPECT_EQ(message_at(cfg, "/study/variables/alpha3_deg"),
            "\"alpha3_deg\" is not a numeric design key (did you mean \"alpha1_deg\"?)");

  std::string text = cfg.dump();
  const std::string extra = "\"alpha3_deg\":[10,20]";
  ASSERT_NE(text.find(extra), std::string::npos);
  text.replace(text.find(extra), extra.size(), "\"alpha1_deg\":[10,20]");
  EXPECT_EQ(only_message_at(issues_of_text(text), "/study/variables/alpha1_deg"),
            "the key appears twice in this object");
}

// ---- the JSON layer ----------------------------------------------------------------------

TEST(ConfigErrors, JsonLayerProblems) {
  EXPECT_EQ(only_message_at(issues_of_text("{\"study\": 1,"), "").rfind("invalid JSON: ", 0), 0u);
  json cfg = read_config("paper_baseline.json");
  cfg["design"]["alpha1_degg"] = 90;
  EXPECT_EQ(message_at(cfg, "/design/alpha1_degg"), "unknown key (did you mean \"alpha1_deg\"?)");
  cfg = read_config("paper_baseline.json");
  cfg["workspace"]["samples"] = 2.5;
  EXPECT_EQ(message_at(cfg, "/workspace/samples"), "expected an integer, got a number 2.5");
}

}  // namespace
}  // namespace spm::studies
