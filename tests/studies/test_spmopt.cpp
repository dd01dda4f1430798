// End-to-end tests of the spmopt command: the shipped configs through the binary, the files'
// contents checked against the library, the bad-input corpus, the command line.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>
#include <algorithm>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli_util.hpp"
#include "spm/clearance.hpp"
#include "spm/evaluate.hpp"
#include "spm/metric_table.hpp"
#include "spm/optim/pareto.hpp"
#include "spm/optim/problem.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/report.hpp"
#include "spm/workspace.hpp"

namespace spm::studies {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

using test::Result;
using test::slurp;
using test::spmopt;
using test::temp_dir;

std::vector<std::vector<std::string>> read_csv(const fs::path& p, std::string* header) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);
  if (header) *header = line;
  std::vector<std::vector<std::string>> rows;
  while (std::getline(in, line)) {
    std::vector<std::string> cells;
    std::string c;
    std::istringstream ls(line);
    while (std::getline(ls, c, ',')) cells.push_back(c);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    rows.push_back(cells);
  }
  return rows;
}

const std::string kConfigs = SPM_CONFIGS_DIR;

TEST(Spmopt, PaperBaselineOutputsMatchTheLibrary) {
  const fs::path out = temp_dir() / "baseline";
  const Result r = spmopt("run " + kConfigs + "/paper_baseline.json --out " + out.string());
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("peak torque"), std::string::npos);
  EXPECT_NE(r.out.find("report: " + (out / "report.html").string()), std::string::npos);
  // The library's own evaluation of the same config.
  const StudyConfig cfg = load_config(kConfigs + "/paper_baseline.json");
  const Model model(cfg.design);
  const auto samples = sample(*make_trajectory(cfg.trajectory), cfg.trajectory.grid);
  Data data(model);
  TimeSeries s;
  const Evaluation ev = evaluate_trajectory(model, data, samples, cfg.eval, &s);
  ASSERT_TRUE(ev.feasible);
  // timeseries.csv: exact header, 651 rows of 24 fields, values round-trip to the last bit.
  std::string header;
  const auto rows = read_csv(out / "timeseries.csv", &header);
  EXPECT_EQ(header, kTimeseriesHeader);
  ASSERT_EQ(rows.size(), 651u);
  for (std::size_t k = 0; k < rows.size(); k += 50) {
    ASSERT_EQ(rows[k].size(), 24u);
    EXPECT_EQ(std::stod(rows[k][23]), s.link_clearance_deg[k]);
    EXPECT_EQ(std::stod(rows[k][0]), s.t[k]);
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(std::stod(rows[k][4 + i]), s.theta[k][i]);
      EXPECT_EQ(std::stod(rows[k][7 + i]), s.thetadot[k][i]);
      EXPECT_EQ(std::stod(rows[k][10 + i]), s.tau[k][i]);
      EXPECT_EQ(std::stod(rows[k][13 + i]), s.tau_acc[k][i]);
      EXPECT_EQ(std::stod(rows[k][19 + i]), s.tau_grav[k][i]);
    }
    EXPECT_EQ(std::stod(rows[k][22]), s.cond[k]);
  }
  // summary.json
  const json sum = json::parse(slurp(out / "summary.json"));
  EXPECT_EQ(sum["feasible"], true);
  EXPECT_EQ(sum["tool"]["version"], SPM_VERSION);
  const json& m = sum["metrics"];
  EXPECT_EQ(m["peak_torque_Nm"].get<double>(), ev.metrics.peak_torque_Nm);
  EXPECT_EQ(m["rms_torque_Nm"].get<double>(), ev.metrics.rms_torque_Nm);
  EXPECT_EQ(m["max_cond"].get<double>(), ev.metrics.max_cond);
  EXPECT_EQ(m["mean_inverse_cond"].get<double>(), ev.metrics.mean_inverse_cond);
  EXPECT_EQ(m["energy_J"].get<double>(), ev.metrics.energy_J);
  EXPECT_EQ(m["serial_margin"].get<double>(), ev.metrics.serial_margin);
  EXPECT_EQ(m["moving_mass_kg"].get<double>(), model.moving_mass);
  EXPECT_EQ(m["gravity_rms_share"].get<double>(), ev.metrics.gravity_rms_share);
  EXPECT_EQ(m["peak_torque_per_joint_Nm"][2].get<double>(), ev.metrics.peak_torque_per_joint_Nm[2]);
  EXPECT_EQ(m["rms_torque_per_joint_Nm"][0].get<double>(), ev.metrics.rms_torque_per_joint_Nm[0]);
  EXPECT_TRUE(m.contains("gci"));
  EXPECT_EQ(sum["config"]["design"]["gamma_deg"].get<double>(), 30.0);
  EXPECT_EQ(sum["config"]["trajectory"]["phi"]["terms"][0]["phase_rad"].get<double>(), -20.0);
  // Unit densities at R = 1 m: gravity dominates; the findings say so.
  EXPECT_EQ(sum["paper_findings"]["rates_smooth_and_singularity_free"], true);
  EXPECT_EQ(sum["paper_findings"]["gravity_term_small"], false);
  // report.html: self-contained, the mechanism and the paper's figures, no script, no network.
  const std::string html = slurp(out / "report.html");
  std::size_t svgs = 0;
  for (std::size_t p = html.find("<svg"); p != std::string::npos; p = html.find("<svg", p + 1))
    ++svgs;
  EXPECT_EQ(svgs, 7u);  // mechanism, Figs. 4-7, condition number, link clearance
  // summary.json says where the links come closest; the drawing is at that instant.
  EXPECT_EQ(sum["link_clearance_at"]["t_s"].get<double>(), ev.metrics.link_clearance_at.t_s);
  EXPECT_EQ(sum["link_clearance_at"]["link_a"], link_name(ev.metrics.link_clearance_at.link_a));
  EXPECT_EQ(sum["metrics"]["link_clearance_deg"].get<double>(), ev.metrics.link_clearance_deg);
  EXPECT_NE(html.find("closest pair of links"), std::string::npos);
  for (const char* text :
       {"Paper findings", "Fig. 4", "Fig. 5", "Fig. 6", "Fig. 7", "Mechanism",
        "gives no link or platform densities", "paper_baseline", "smooth and singularity-free"})
    EXPECT_NE(html.find(text), std::string::npos) << text;
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("src=\"http"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  EXPECT_EQ(html.find("nan"), std::string::npos);
  fs::remove_all(out.parent_path());
}

TEST(Spmopt, RealisticPrototypeIsFeasibleAndScalesAsExpected) {
  const fs::path out = temp_dir() / "realistic";
  const Result r =
      spmopt("run " + kConfigs + "/paper_realistic.json --quiet --out " + out.string());
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(r.out.empty());  // --quiet
  const json sum = json::parse(slurp(out / "summary.json"));
  EXPECT_EQ(sum["feasible"], true);
  EXPECT_EQ(sum["config"]["design"]["radius_m"].get<double>(), 0.15);
  // Same geometry as the baseline, so the same conditioning (it does not depend on size).
  EXPECT_NEAR(sum["metrics"]["max_cond"].get<double>(), 1.9596023, 1e-6);
  // Masses: 6 links of 0.432 kg/m x 0.15 m x pi/2, platform 2700 x 0.15^3 x sqrt(3)/4 sin^2(30)
  // cos(30).
  const double links = 6 * 0.432 * 0.15 * std::numbers::pi / 2;
  const double plat =
      2700 * std::pow(0.15, 3) * std::sqrt(3.0) / 4 * 0.25 * std::cos(std::numbers::pi / 6);
  EXPECT_NEAR(sum["metrics"]["moving_mass_kg"].get<double>(), links + plat, 1e-12);
  EXPECT_NEAR(sum["masses_kg"]["platform"].get<double>(), plat, 1e-12);
  fs::remove_all(out.parent_path());
}

/// The plots of a sweep report: one per atlas metric of the table (the workspace's only with a
/// workspace region).
std::size_t atlas_maps(bool workspace) {
  std::size_t n = 0;
  for (const MetricDef& d : metric_table()) n += d.atlas && (workspace || !d.needs_workspace);
  return n;
}

TEST(Spmopt, AtlasSweepIsReproducibleAcrossThreadCountsAndMatchesDirectEvaluation) {
  const fs::path d = temp_dir();
  const Result r1 = spmopt("run " + kConfigs + "/atlas_alpha1_alpha2.json --threads 1 --out " +
                           (d / "t1").string());
  const Result r2 = spmopt("run " + kConfigs + "/atlas_alpha1_alpha2.json --threads 2 --out " +
                           (d / "t2").string());
  ASSERT_EQ(r1.rc, 0) << r1.err;
  ASSERT_EQ(r2.rc, 0) << r2.err;
  const std::string csv1 = slurp(d / "t1" / "sweep.csv");
  EXPECT_EQ(csv1, slurp(d / "t2" / "sweep.csv"));
  std::string header;
  const auto rows = read_csv(d / "t1" / "sweep.csv", &header);
  ASSERT_EQ(rows.size(), 961u);
  EXPECT_EQ(header.rfind("alpha1_deg,alpha2_deg,feasible,peak_torque_Nm,", 0), 0u);
  const json sum = json::parse(slurp(d / "t1" / "summary.json"));
  EXPECT_EQ(sum["threads"], 1);
  std::size_t feasible = 0;
  for (const auto& row : rows) feasible += row[2] == "true" ? 1 : 0;
  EXPECT_EQ(sum["feasible_points"].get<std::size_t>(), feasible);
  EXPECT_GT(feasible, 800u);
  EXPECT_LT(feasible, 961u);  // the corners of the atlas cannot follow the path
  // Row (alpha1 = 84, alpha2 = 108) against a direct evaluation of that design.
  const StudyConfig cfg = load_config(kConfigs + "/atlas_alpha1_alpha2.json");
  DesignParams p = cfg.design;
  set_design_key(p, "alpha1_deg", 84);
  set_design_key(p, "alpha2_deg", 108);
  const Model model(p);
  Data data(model);
  const auto samples = sample(*make_trajectory(cfg.trajectory), cfg.trajectory.grid);
  const Evaluation ev = evaluate_trajectory(model, data, samples, cfg.eval);
  // Columns by their header names (the metric table's order is not a contract).
  std::vector<std::string> names;
  for (std::size_t a = 0, b; a <= header.size(); a = b + 1) {
    b = header.find(',', a);
    if (b == std::string::npos) b = header.size();
    names.push_back(header.substr(a, b - a));
  }
  auto col = [&](const std::string& n) {
    const auto it = std::find(names.begin(), names.end(), n);
    EXPECT_NE(it, names.end()) << n;
    return static_cast<std::size_t>(it - names.begin());
  };
  bool found = false;
  for (const auto& row : rows)
    if (row[0] == "84" && row[1] == "108") {
      found = true;
      EXPECT_EQ(row[2], ev.feasible ? "true" : "false");
      EXPECT_EQ(std::stod(row[col("peak_torque_Nm")]), ev.metrics.peak_torque_Nm);
      EXPECT_EQ(std::stod(row[col("rms_torque_Nm")]), ev.metrics.rms_torque_Nm);
      EXPECT_EQ(std::stod(row[col("max_cond")]), ev.metrics.max_cond);
      EXPECT_EQ(std::stod(row[col("peak_thetadot_rad_per_s")]), ev.metrics.peak_thetadot_rad_per_s);
      EXPECT_EQ(std::stod(row[col("peak_torque_per_joint2_Nm")]),
                ev.metrics.peak_torque_per_joint_Nm[1]);
      EXPECT_EQ(std::stod(row[col("link_clearance_deg")]), ev.metrics.link_clearance_deg);
      // The workspace's clearance: that of the design's workspace, as workspace_gci gives it.
      const WorkspaceResult w =
          workspace_gci(model, data, workspace_orientations(*cfg.workspace), cfg.eval);
      EXPECT_EQ(std::stod(row[col("workspace_link_clearance_deg")]), w.link_clearance_deg);
      EXPECT_EQ(std::stod(row[col("gci")]), w.gci);
    }
  EXPECT_TRUE(found);
  // Infeasible rows: empty metrics and a reason.
  for (const auto& row : rows)
    if (row[2] == "false") {
      EXPECT_TRUE(row[3].empty());
      EXPECT_FALSE(row[row.size() - 3].empty());
    }
  const std::string html = slurp(d / "t1" / "report.html");
  std::size_t svgs = 0;
  for (std::size_t p2 = html.find("<svg"); p2 != std::string::npos; p2 = html.find("<svg", p2 + 1))
    ++svgs;
  EXPECT_EQ(svgs, atlas_maps(true));  // peak, RMS, max cond, mean 1/kappa, clearances, GCI
  EXPECT_NE(html.find("Best feasible designs"), std::string::npos);
  EXPECT_NE(html.find("no_ik_root"), std::string::npos);
  fs::remove_all(d);
}

TEST(Spmopt, OneParameterSweepAndCsvTrajectory) {
  const fs::path d = temp_dir();
  std::ofstream(d / "traj.csv") << slurp(SPM_TEST_DATA_DIR "/paper_trajectory_coarse.csv");
  json cfg = json::parse(slurp(kConfigs + "/paper_realistic.json"));
  cfg["study"] = {{"kind", "sweep"},
                  {"name", "beta_line"},
                  {"vary", {{"beta_deg", {{"from", 30}, {"to", 80}, {"steps", 11}}}}}};
  cfg["trajectory"] = {{"kind", "csv"}, {"file", "traj.csv"}, {"dt_s", 0.01}};
  cfg.erase("workspace");
  std::ofstream(d / "cfg.json") << cfg.dump(1);
  const Result v = spmopt("validate " + (d / "cfg.json").string());
  EXPECT_EQ(v.rc, 0) << v.err;
  EXPECT_NE(v.out.find("is valid"), std::string::npos);
  const Result r = spmopt("run " + (d / "cfg.json").string() + " --out " + (d / "o").string());
  ASSERT_EQ(r.rc, 0) << r.err;
  const auto rows = read_csv(d / "o" / "sweep.csv", nullptr);
  ASSERT_EQ(rows.size(), 11u);
  EXPECT_EQ(rows[0][0], "30");
  EXPECT_EQ(rows[10][0], "80");
  const std::string html = slurp(d / "o" / "report.html");
  std::size_t svgs = 0;
  for (std::size_t p = html.find("<svg"); p != std::string::npos; p = html.find("<svg", p + 1))
    ++svgs;
  EXPECT_EQ(svgs, atlas_maps(false));  // one line plot per atlas metric, no workspace
  fs::remove_all(d);
}

TEST(Spmopt, InfeasibleDesignIsAResultNotAnError) {
  const fs::path d = temp_dir();
  json cfg = json::parse(slurp(kConfigs + "/paper_baseline.json"));
  cfg["design"]["alpha1_deg"] = 55;
  cfg["design"]["alpha2_deg"] = 55;
  cfg["trajectory"]["phi"] = {{"fn", "sin"}, {"amplitude_rad", 0.6}, {"omega_rad_per_s", 1.0}};
  std::ofstream(d / "cfg.json") << cfg.dump(1);
  const Result r = spmopt("run " + (d / "cfg.json").string() + " --out " + (d / "o").string());
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("INFEASIBLE"), std::string::npos);
  const json sum = json::parse(slurp(d / "o" / "summary.json"));
  EXPECT_EQ(sum["feasible"], false);
  EXPECT_TRUE(sum["metrics"].is_null());
  EXPECT_TRUE(sum["infeasible"]["reason"] == "no_ik_root" ||
              sum["infeasible"]["reason"] == "serial_singularity");
  EXPECT_GT(sum["infeasible"]["t_s"].get<double>(), 0);
  EXPECT_TRUE(sum["infeasible"]["leg"].is_number_integer());
  const auto rows = read_csv(d / "o" / "timeseries.csv", nullptr);
  EXPECT_EQ(rows.size(), sum["metrics_before_infeasible"]["samples"].get<std::size_t>());
  EXPECT_NE(slurp(d / "o" / "report.html").find("Infeasible"), std::string::npos);
  fs::remove_all(d);
}

TEST(Spmopt, BadInputCorpusExitsTwoNamesThePathAndWritesNothing) {
  std::ifstream list(SPM_TEST_DATA_DIR "/bad/expected.tsv");
  std::string line;
  int checked = 0;
  while (std::getline(list, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto tab = line.find('\t');
    const std::string file = line.substr(0, tab), expected = line.substr(tab + 1);
    const fs::path d = temp_dir();
    const fs::path out = d / "out";
    const Result r = spmopt("run " SPM_TEST_DATA_DIR "/bad/" + file + " --out " + out.string());
    EXPECT_EQ(r.rc, 2) << file;
    EXPECT_NE(r.err.find(expected), std::string::npos)
        << file << "\nexpected: " << expected << "\ngot: " << r.err;
    EXPECT_FALSE(fs::exists(out)) << file << " created its output folder";
    // validate says the same
    const Result v = spmopt("validate " SPM_TEST_DATA_DIR "/bad/" + file);
    EXPECT_EQ(v.rc, 2) << file;
    fs::remove_all(d);
    ++checked;
  }
  // Every config of the corpus is listed (a file left out would never be checked).
  int files = 0;
  for (const auto& e : fs::directory_iterator(SPM_TEST_DATA_DIR "/bad"))
    files += e.path().extension() == ".json" ? 1 : 0;
  EXPECT_EQ(checked, files);
}

TEST(Spmopt, EveryProblemIsReportedAtOnce) {
  const fs::path d = temp_dir();
  json cfg = json::parse(slurp(kConfigs + "/paper_baseline.json"));
  cfg["design"]["alpha1_deg"] = 200;
  cfg["design"]["radius_m"] = -1;
  cfg["trajectory"]["dt_s"] = 0;
  cfg["extra"] = 1;
  std::ofstream(d / "cfg.json") << cfg.dump(1);
  const Result r = spmopt("validate " + (d / "cfg.json").string());
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("4 problems"), std::string::npos) << r.err;
  for (const char* p : {"/design/alpha1_deg", "/design/radius_m", "/trajectory/dt_s", "/extra"})
    EXPECT_NE(r.err.find(p), std::string::npos) << p;
  fs::remove_all(d);
}

TEST(Spmopt, UnwritableOutputFolderExitsTwo) {
  const fs::path d = temp_dir();
  std::ofstream(d / "a_file") << "x";
  Result r = spmopt("run " + kConfigs + "/paper_baseline.json --out " + (d / "a_file").string());
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("a_file exists and is not a folder"), std::string::npos) << r.err;
  r = spmopt("run " + kConfigs + "/paper_baseline.json --out " + (d / "a_file" / "sub").string());
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("cannot create output folder"), std::string::npos) << r.err;
  if (::geteuid() != 0) {  // root writes anywhere
    fs::create_directories(d / "ro");
    fs::permissions(d / "ro", fs::perms::owner_read | fs::perms::owner_exec);
    r = spmopt("run " + kConfigs + "/paper_baseline.json --out " + (d / "ro").string());
    EXPECT_EQ(r.rc, 2);
    EXPECT_NE(r.err.find("is not writable"), std::string::npos) << r.err;
    fs::permissions(d / "ro", fs::perms::owner_all);
  }
  fs::remove_all(d);
}

TEST(Spmopt, RerunReplacesFilesWholeAndLeavesNoTemporaries) {
  const fs::path d = temp_dir();
  const std::string args =
      "run " + kConfigs + "/paper_baseline.json --quiet --out " + (d / "o").string();
  ASSERT_EQ(spmopt(args).rc, 0);
  const std::string first = slurp(d / "o" / "timeseries.csv");
  ASSERT_EQ(spmopt(args + " --force").rc, 0);
  EXPECT_EQ(slurp(d / "o" / "timeseries.csv"), first);  // deterministic
  for (const auto& e : fs::directory_iterator(d / "o"))
    EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos) << e.path();
  fs::remove_all(d);
}

void check_optimize_outputs(const fs::path& out, std::size_t starts) {
  const json r = json::parse(slurp(out / "result.json"));
  EXPECT_EQ(r["tool"]["version"], SPM_VERSION);
  EXPECT_TRUE(r.contains("seed"));
  ASSERT_FALSE(r["best"].is_null());
  EXPECT_EQ(r["best"]["feasible"], true);
  const double best = r["best"]["objective"].get<double>(),
               ref = r["reference"]["objective"].get<double>();
  EXPECT_LT(best, ref);
  EXPECT_NEAR(r["improvement_relative"].get<double>(), (ref - best) / ref, 1e-12);
  for (const auto& c : r["best"]["constraints"]) {
    if (c.contains("min")) {
      EXPECT_GE(c["value"].get<double>(), c["min"].get<double>() * (1 - 1e-6)) << c.dump();
    }
    if (c.contains("max")) {
      EXPECT_LE(c["value"].get<double>(), c["max"].get<double>() * (1 + 1e-6)) << c.dump();
    }
    EXPECT_TRUE(c.contains("active"));
  }
  ASSERT_EQ(r["starts"].size(), starts);
  std::size_t evals = 0;
  for (const auto& st : r["starts"]) {
    EXPECT_FALSE(st["status"].get<std::string>().empty());
    evals += st["evaluations"].get<std::size_t>();
  }
  EXPECT_EQ(r["evaluations"].get<std::size_t>(), evals);
  std::string header;
  const auto rows = read_csv(out / "history.csv", &header);
  EXPECT_EQ(rows.size(), evals);
  EXPECT_EQ(header.rfind("start,index,", 0), 0u);
  const std::string html = slurp(out / "report.html");
  std::size_t svgs = 0;
  for (std::size_t p = html.find("<svg"); p != std::string::npos; p = html.find("<svg", p + 1))
    ++svgs;
  EXPECT_EQ(svgs, 4u);  // convergence, torques, gravity terms, condition number
  for (const char* text :
       {"Convergence", "Best design beside the design block", "Starts", "Formulation"})
    EXPECT_NE(html.find(text), std::string::npos) << text;
  // best.design is usable as is: an evaluate study of it reproduces best.metrics.
  json cfg = r["config"];
  cfg["study"] = {{"kind", "evaluate"}, {"name", "check_best"}};
  cfg["design"] = r["best"]["design"];
  const fs::path d = temp_dir();
  std::ofstream(d / "best.json") << cfg.dump(1);
  const Result e =
      spmopt("run " + (d / "best.json").string() + " --quiet --out " + (d / "o").string());
  ASSERT_EQ(e.rc, 0) << e.err;
  const json sum = json::parse(slurp(d / "o" / "summary.json"));
  EXPECT_EQ(sum["metrics"]["rms_torque_Nm"].get<double>(),
            r["best"]["metrics"]["rms_torque_Nm"].get<double>());
  EXPECT_EQ(sum["metrics"]["max_cond"].get<double>(),
            r["best"]["metrics"]["max_cond"].get<double>());
  fs::remove_all(d);
}

TEST(Spmopt, OptimizeStudiesImproveOnThePaperDesignWithinTheirBudget) {
  const fs::path d = temp_dir();
  for (const auto& [config, starts] :
       {std::pair<const char*, std::size_t>{"optimize_rms_torque", 16}, {"optimize_ipopt", 4}}) {
    const auto t0 = std::chrono::steady_clock::now();
    const Result r =
        spmopt("run " + kConfigs + "/" + config + ".json --out " + (d / config).string());
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_EQ(r.rc, 0) << r.err;
    EXPECT_LT(seconds, 120.0 * SPM_TEST_TIME_SCALE) << config;  // scaled under sanitizers
    EXPECT_NE(r.out.find("better)"), std::string::npos) << r.out;
    check_optimize_outputs(d / config, starts);
  }
  fs::remove_all(d);
}

TEST(Spmopt, OptimizeIsReproducibleAcrossThreadCounts) {
  const fs::path d = temp_dir();
  json cfg = json::parse(slurp(kConfigs + "/optimize_rms_torque.json"));
  cfg["study"]["algorithm"]["max_evals"] = 300;
  cfg["study"]["algorithm"]["starts"] = 6;
  cfg["study"]["algorithm"]["name"] = "nlopt:GN_ISRES";  // stochastic: NLopt's per-thread seed
  std::ofstream(d / "cfg.json") << cfg.dump(1);
  ASSERT_EQ(spmopt("run " + (d / "cfg.json").string() + " --quiet --threads 1 --out " +
                   (d / "a").string())
                .rc,
            0);
  ASSERT_EQ(spmopt("run " + (d / "cfg.json").string() + " --quiet --threads 2 --out " +
                   (d / "b").string())
                .rc,
            0);
  EXPECT_EQ(slurp(d / "a" / "history.csv"), slurp(d / "b" / "history.csv"));
  const json a = json::parse(slurp(d / "a" / "result.json")),
             b = json::parse(slurp(d / "b" / "result.json"));
  EXPECT_EQ(a["best"], b["best"]);
  EXPECT_EQ(a["threads"], 1);
  EXPECT_EQ(b["threads"], 2);
  for (std::size_t s = 0; s < a["starts"].size(); ++s) {
    EXPECT_EQ(a["starts"][s]["end"], b["starts"][s]["end"]);
    EXPECT_EQ(a["starts"][s]["status"], b["starts"][s]["status"]);
  }
  fs::remove_all(d);
}

TEST(Spmopt, StudiesWithNothingToPlotStillSucceed) {
  const fs::path d = temp_dir();
  // The split is undefined on every sample (phi = 0): its figures become notes, the run succeeds.
  json cfg = json::parse(slurp(kConfigs + "/paper_baseline.json"));
  cfg["trajectory"]["phi"] = {{"fn", "sin"}, {"amplitude_rad", 0.0}, {"omega_rad_per_s", 1.0}};
  cfg["report"] = {{"paper_findings", true}};  // not the paper's trajectory: asked for
  std::ofstream(d / "nosplit.json") << cfg.dump(1);
  Result r =
      spmopt("run " + (d / "nosplit.json").string() + " --quiet --out " + (d / "a").string());
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(slurp(d / "a" / "report.html").find("Plot omitted"), std::string::npos);
  const json sum = json::parse(slurp(d / "a" / "summary.json"));
  EXPECT_TRUE(sum["paper_findings"]["gravity_term_small"].is_null());
  EXPECT_TRUE(sum["metrics"]["gravity_rms_share"].is_null());
  // Every design of a sweep infeasible.
  json sw = json::parse(slurp(kConfigs + "/paper_baseline.json"));
  sw["study"] = {{"kind", "sweep"},
                 {"name", "allbad"},
                 {"vary", {{"alpha1_deg", {{"from", 30}, {"to", 40}, {"steps", 3}}}}}};
  sw["design"]["alpha2_deg"] = 40;
  std::ofstream(d / "sweep.json") << sw.dump(1);
  r = spmopt("run " + (d / "sweep.json").string() + " --quiet --out " + (d / "b").string());
  ASSERT_EQ(r.rc, 0) << r.err;
  for (const auto& row : read_csv(d / "b" / "sweep.csv", nullptr)) EXPECT_EQ(row[1], "false");
  // An optimize study that finds no feasible design.
  json op = json::parse(slurp(kConfigs + "/optimize_rms_torque.json"));
  op["study"]["constraints"] = {{{"metric", "max_cond"}, {"max", 1.0}}};
  op["study"]["algorithm"]["max_evals"] = 40;
  op["study"]["algorithm"]["starts"] = 2;
  std::ofstream(d / "opt.json") << op.dump(1);
  r = spmopt("run " + (d / "opt.json").string() + " --out " + (d / "c").string());
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("no feasible design found"), std::string::npos);
  EXPECT_TRUE(json::parse(slurp(d / "c" / "result.json"))["best"].is_null());
  EXPECT_TRUE(fs::exists(d / "c" / "report.html"));
  fs::remove_all(d);
}

TEST(Spmopt, EvaluationBudgetIsExactAndCsvWithByteOrderMarkIsRead) {
  const fs::path d = temp_dir();
  json op = json::parse(slurp(kConfigs + "/optimize_rms_torque.json"));
  for (int budget : {1, 5}) {
    op["study"]["algorithm"]["max_evals"] = budget;
    op["study"]["algorithm"]["starts"] = 3;
    std::ofstream(d / "opt.json") << op.dump(1);
    const fs::path out = d / ("o" + std::to_string(budget));
    ASSERT_EQ(spmopt("run " + (d / "opt.json").string() + " --quiet --out " + out.string()).rc, 0);
    const json r = json::parse(slurp(out / "result.json"));
    for (const auto& st : r["starts"]) EXPECT_LE(st["evaluations"].get<int>(), budget) << st.dump();
    EXPECT_EQ(r["starts"][0]["evaluations"].get<int>(), budget);
    // The start point is evaluated once, not once more by the solver.
    const auto rows = read_csv(out / "history.csv", nullptr);
    if (budget > 1) {
      EXPECT_NE(std::vector<std::string>(rows[0].begin() + 2, rows[0].end()),
                std::vector<std::string>(rows[1].begin() + 2, rows[1].end()));
    }
  }
  std::ofstream(d / "bom.csv") << "\xEF\xBB\xBF"
                               << slurp(SPM_TEST_DATA_DIR "/paper_trajectory_coarse.csv");
  json cfg = json::parse(slurp(kConfigs + "/paper_baseline.json"));
  cfg["trajectory"] = {{"kind", "csv"}, {"file", "bom.csv"}, {"dt_s", 0.05}};
  std::ofstream(d / "bom.json") << cfg.dump(1);
  const Result v = spmopt("validate " + (d / "bom.json").string());
  EXPECT_EQ(v.rc, 0) << v.err;
  fs::remove_all(d);
}

json small_pareto() {
  json cfg = json::parse(slurp(kConfigs + "/paper_pareto.json"));
  cfg["study"].erase("reference_front");  // a path relative to configs/, of another problem
  cfg["trajectory"]["dt_s"] = 0.05;
  cfg["study"]["methods"] =
      json::array({{{"name", "nnc"},
                    {"points", 7},
                    {"algorithm", {{"name", "nlopt:LD_SLSQP"}, {"max_evals", 30}}}},
                   {{"name", "epsilon_constraint"},
                    {"points", 5},
                    {"algorithm", {{"name", "nlopt:LN_COBYLA"}, {"max_evals", 40}}}},
                   {{"name", "nsga2"}, {"population", 16}, {"generations", 10}, {"seed", 3}}});
  return cfg;
}

TEST(Spmopt, AParetoStudyNamingNoMethodRunsTheHybridWithinItsBudget) {
  const fs::path d = temp_dir();
  json cfg = small_pareto();
  cfg["study"].erase("methods");
  std::ofstream(d / "p.json") << cfg.dump(1);
  const Result r =
      spmopt("run " + (d / "p.json").string() + " --threads 2 --out " + (d / "a").string());
  ASSERT_EQ(r.rc, 0) << r.err;
  const json f = json::parse(slurp(d / "a" / "front.json"));
  // The default, as the resolved config records it: 40 x 15 evaluations of exploration (30% of
  // the budget), COBYLA with 30 evaluations per subproblem.
  const json& m = f["config"]["study"]["methods"];
  ASSERT_EQ(m.size(), 1u);
  EXPECT_EQ(m[0]["name"], "hybrid");
  EXPECT_EQ(m[0]["evaluations"], 2000);
  EXPECT_EQ(m[0]["population"], 40);
  EXPECT_EQ(m[0]["generations"], 14);
  EXPECT_EQ(m[0]["algorithm"]["name"], "nlopt:LN_COBYLA");
  EXPECT_EQ(m[0]["algorithm"]["max_evals"], 30);
  const json& run = f["methods"][0];
  EXPECT_EQ(run["method"], "hybrid (nlopt:LN_COBYLA)");
  // Within the budget, and short of it by less than one round (8 subproblems of 30 + 1). The
  // cost counts every evaluation: the rows, and one start-point evaluation per solve (three
  // anchor solves per objective, then one per gap subproblem).
  std::string header;
  const std::size_t rows = read_csv(d / "a" / "all_evaluations.csv", &header).size();
  EXPECT_EQ(run["evaluations"].get<std::size_t>(), rows);
  EXPECT_EQ(run["gradient_evaluations"], 0);
  const std::size_t solves = 3 * 2 + run["subproblems"].get<std::size_t>();
  EXPECT_EQ(run["unrecorded_evaluations"].get<std::size_t>(), solves);
  EXPECT_EQ(run["evaluation_cost"].get<std::size_t>(), rows + solves);
  EXPECT_LE(rows + solves, 2000u);
  EXPECT_GT(rows + solves, 2000u - 8u * 31u);
  EXPECT_GT(run["subproblems"].get<int>(), 8);
  // A gradient-based algorithm: each of its evaluations costs kGradientEvaluationCost (9).
  cfg["study"]["method"] = {{"name", "hybrid"},
                            {"evaluations", 1500},
                            {"population", 16},
                            {"generations", 9},
                            {"algorithm", {{"name", "nlopt:LD_SLSQP"}, {"max_evals", 8}}}};
  std::ofstream(d / "g.json") << cfg.dump(1);
  ASSERT_EQ(spmopt("run " + (d / "g.json").string() + " --quiet --out " + (d / "g").string()).rc,
            0);
  const json g = json::parse(slurp(d / "g" / "front.json"))["methods"][0];
  const std::size_t evals = g["evaluations"], grads = g["gradient_evaluations"];
  EXPECT_GT(grads, 0u);
  EXPECT_LE(grads, evals - 160u);  // NSGA-II's 160 have none
  EXPECT_EQ(g["evaluation_cost"].get<std::size_t>(),
            evals + 8 * grads + g["unrecorded_evaluations"].get<std::size_t>());
  EXPECT_LE(g["evaluation_cost"].get<std::size_t>(), 1500u);
  fs::remove_all(d);
}

TEST(Spmopt, ParetoFrontIsFeasibleNonDominatedAndReproducible) {
  const fs::path d = temp_dir();
  std::ofstream(d / "p.json") << small_pareto().dump(1);
  const Result r =
      spmopt("run " + (d / "p.json").string() + " --threads 2 --out " + (d / "a").string());
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("merged front"), std::string::npos);
  const json f = json::parse(slurp(d / "a" / "front.json"));
  const auto& front = f["front"];
  ASSERT_GE(front.size(), 5u);
  std::string header;
  const auto rows = read_csv(d / "a" / "front.csv", &header);
  EXPECT_EQ(rows.size(), front.size());
  // The design block flattened (its keys in order; the payload's members under "payload.").
  EXPECT_EQ(header.rfind("actuator_inertia_kg_m2,alpha1_deg,alpha2_deg,beta_deg,distal_density_kg_"
                         "per_m,gamma_deg,link_layers,payload.com_m,payload.inertia_kg_m2,payload."
                         "mass_kg,platform_density_kg_per_m3,",
                         0),
            0u)
      << header;
  EXPECT_NE(header.find(",peak_torque_Nm,"), std::string::npos);
  EXPECT_NE(header.find(",method,subproblem"), std::string::npos);
  // Feasible, and no front point dominates another (minimize peak torque, maximize 1/kappa).
  for (const auto& p : front)
    EXPECT_GE(p["metrics"]["serial_margin"].get<double>(), 0.1 * (1 - 1e-6));
  for (const auto& a : front)
    for (const auto& b : front) {
      const double ta = a["objectives"][0].get<double>(), tb = b["objectives"][0].get<double>();
      const double ka = a["objectives"][1].get<double>(), kb = b["objectives"][1].get<double>();
      EXPECT_FALSE(ta <= tb && ka >= kb && (ta < tb || ka > kb))
          << a.dump() << " dominates " << b.dump();
    }
  EXPECT_GT(f["hypervolume_merged"].get<double>(), 0);
  EXPECT_EQ(f["methods"].size(), 3u);
  // Any front design through an evaluate config reproduces its objectives exactly.
  for (std::size_t k : {std::size_t{0}, front.size() / 2, front.size() - 1}) {
    json e = small_pareto();
    e["study"] = {{"kind", "evaluate"}, {"name", "front_point"}};
    e["design"] = front[k]["design"];
    std::ofstream(d / "e.json") << e.dump(1);
    ASSERT_EQ(
        spmopt("run " + (d / "e.json").string() + " --quiet --force --out " + (d / "e").string())
            .rc,
        0);
    const json sum = json::parse(slurp(d / "e" / "summary.json"));
    EXPECT_EQ(sum["metrics"]["peak_torque_Nm"].get<double>(),
              front[k]["objectives"][0].get<double>());
    EXPECT_EQ(sum["metrics"]["mean_inverse_cond"].get<double>(),
              front[k]["objectives"][1].get<double>());
  }
  const std::string html = slurp(d / "a" / "report.html");
  EXPECT_NE(html.find("knee"), std::string::npos);
  EXPECT_NE(html.find("design block"), std::string::npos);
  // The user's design block is never called the paper's.
  EXPECT_EQ(html.find("(paper)"), std::string::npos);
  EXPECT_EQ(html.find("the paper's design"), std::string::npos);
  std::size_t svgs = 0;
  for (std::size_t q = html.find("<svg"); q != std::string::npos; q = html.find("<svg", q + 1))
    ++svgs;
  EXPECT_EQ(svgs, 5u);  // the front; torques of the design block, the knee and the two extremes
  // The same seed on one thread: the same files.
  ASSERT_EQ(
      spmopt("run " + (d / "p.json").string() + " --quiet --threads 1 --out " + (d / "b").string())
          .rc,
      0);
  EXPECT_EQ(slurp(d / "a" / "front.csv"), slurp(d / "b" / "front.csv"));
  EXPECT_EQ(slurp(d / "a" / "all_evaluations.csv"), slurp(d / "b" / "all_evaluations.csv"));
  fs::remove_all(d);
}

/// The largest gap of a two-objective front, recomputed independently of optim::largest_gap:
/// the points normalized by (f - lo) / (hi - lo), sorted by the first objective, the largest
/// distance between consecutive ones; `between` the two points (in the input's coordinates).
double recomputed_gap(std::vector<std::pair<double, double>> pts, std::pair<double, double> lo,
                      std::pair<double, double> hi,
                      std::pair<std::pair<double, double>, std::pair<double, double>>* between) {
  std::sort(pts.begin(), pts.end());
  double g = -1;
  for (std::size_t i = 1; i < pts.size(); ++i) {
    const double dx = (pts[i].first - pts[i - 1].first) / (hi.first - lo.first),
                 dy = (pts[i].second - pts[i - 1].second) / (hi.second - lo.second);
    if (std::hypot(dx, dy) > g) {
      g = std::hypot(dx, dy);
      if (between) *between = {pts[i - 1], pts[i]};
    }
  }
  return g;
}

/// The objective columns (peak_torque_Nm, mean_inverse_cond) of a study's CSV file: the rows of
/// `method` (empty: every row) and, when `feasible_only`, only the feasible ones.
std::vector<std::pair<double, double>> objective_columns(const fs::path& csv,
                                                         const std::string& method = "",
                                                         bool feasible_only = false) {
  std::string header;
  const auto rows = read_csv(csv, &header);
  std::vector<std::string> names;
  std::istringstream hs(header);
  for (std::string c; std::getline(hs, c, ',');) names.push_back(c);
  auto col = [&](const std::string& n) {
    return std::size_t(std::find(names.begin(), names.end(), n) - names.begin());
  };
  const std::size_t t = col("peak_torque_Nm"), k = col("mean_inverse_cond"), m = col("method"),
                    f = col("feasible");
  std::vector<std::pair<double, double>> out;
  for (const auto& r : rows) {
    if (!method.empty() && r.at(m) != method) continue;
    if (feasible_only && r.at(f) != "true") continue;
    out.push_back({std::stod(r.at(t)), std::stod(r.at(k))});
  }
  return out;
}

TEST(Spmopt, DefaultParetoStudyFrontIsFeasibleNonDominatedAndReproducesExactly) {
  // The default job itself (configs/paper_pareto.json, about 10 s here; its speed and its share
  // of the reference front are bench material, scripts/bench.sh, not a test's).
  const fs::path d = temp_dir();
  const Result r = spmopt("run " + kConfigs + "/paper_pareto.json --out " + (d / "a").string());
  ASSERT_EQ(r.rc, 0) << r.err;
  const json f = json::parse(slurp(d / "a" / "front.json"));
  const StudyConfig cfg = load_config(kConfigs + "/paper_pareto.json");
  optim::ProblemSpec spec;
  spec.base = cfg.design;
  spec.variables = cfg.pareto->variables;
  spec.constraints = cfg.pareto->constraints;
  spec.eval = cfg.eval;
  spec.samples = std::make_shared<const std::vector<PoseSample>>(
      sample(*make_trajectory(cfg.trajectory), cfg.trajectory.grid));
  ASSERT_GE(f["front"].size(), 50u);
  for (const auto& p : f["front"]) {
    std::vector<double> x;
    for (const auto& v : spec.variables) x.push_back(p["design"][v.key].get<double>());
    const optim::PointEval e = optim::evaluate_point(spec, x);
    ASSERT_TRUE(e.design_feasible);
    EXPECT_LE(e.bound_violation, 1e-6);
    EXPECT_EQ(e.metrics.peak_torque_Nm, p["objectives"][0].get<double>());
    EXPECT_EQ(e.metrics.mean_inverse_cond, p["objectives"][1].get<double>());
  }
  for (std::size_t a = 0; a < f["front"].size(); ++a)
    for (std::size_t b = 0; b < f["front"].size(); ++b) {
      const auto& pa = f["front"][a]["objectives"];
      const auto& pb = f["front"][b]["objectives"];
      const double ta = pa[0].get<double>(), tb = pb[0].get<double>(), ka = pa[1].get<double>(),
                   kb = pb[1].get<double>();
      EXPECT_FALSE(ta <= tb && ka >= kb && (ta < tb || ka > kb)) << a << " dominates " << b;
    }
  // The design block (the paper's design) is dominated by some front designs, and the best
  // method reaches nearly the merged front's hypervolume.
  EXPECT_FALSE(f["baseline"]["dominated_by"].empty());
  double best = 0;
  for (const auto& m : f["methods"])
    best = std::max(best, m["hypervolume_ratio_to_merged"].get<double>());
  EXPECT_GT(best, 0.995);
  // The dense reference front (study.reference_front): its hypervolume under the reported
  // reference point (the reference front's nadir padded by 10%), computed here independently as
  // a two-objective staircase, and every share reported of it. 1e-12: pagmo sums the same boxes
  // in another order.
  std::vector<std::pair<double, double>> pts;  // minimized: (peak torque, -mean 1/kappa)
  {
    std::ifstream in(kConfigs + "/../bench/reference/paper_pareto_front.csv");
    std::string line;
    std::getline(in, line);
    ASSERT_EQ(line, "# problem_hash: " + f["problem_hash"].get<std::string>());
    std::getline(in, line);
    ASSERT_EQ(line, "peak_torque_Nm,mean_inverse_cond");
    while (std::getline(in, line)) {
      const std::size_t c = line.find(',');
      pts.push_back({std::stod(line.substr(0, c)), -std::stod(line.substr(c + 1))});
    }
  }
  ASSERT_GT(pts.size(), 1000u);
  double hi0 = -1e300, hi1 = -1e300, lo0 = 1e300, lo1 = 1e300;
  for (const auto& [a, b] : pts) {
    hi0 = std::max(hi0, a), hi1 = std::max(hi1, b), lo0 = std::min(lo0, a), lo1 = std::min(lo1, b);
  }
  const double r0 = hi0 + 0.1 * (hi0 - lo0), r1 = hi1 + 0.1 * (hi1 - lo1);
  ASSERT_EQ(f["reference_point_source"], "nadir of the reference front padded by 10%");
  EXPECT_NEAR(f["reference_point"][0].get<double>(), r0, 1e-12 * r0);
  EXPECT_NEAR(-f["reference_point"][1].get<double>(), r1, 1e-12 * std::abs(r1));
  std::sort(pts.begin(), pts.end());
  double hv = 0, level = r1;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    level = std::min(level, pts[i].second);
    const double next = i + 1 < pts.size() ? pts[i + 1].first : r0;
    hv += (next - pts[i].first) * (r1 - level);
  }
  const json& rf = f["reference_front"];
  EXPECT_TRUE(rf["warning"].is_null());
  EXPECT_EQ(rf["problem_hash"], f["problem_hash"]);
  EXPECT_EQ(rf["points"].get<std::size_t>(), pts.size());
  EXPECT_NEAR(rf["hypervolume"].get<double>(), hv, 1e-12 * hv);
  const double merged = f["hypervolume_merged"].get<double>();
  EXPECT_DOUBLE_EQ(rf["merged_share"].get<double>(), merged / rf["hypervolume"].get<double>());
  EXPECT_LE(merged, hv * (1 + 1e-12));  // the study does not beat the dense front
  for (const auto& m : f["methods"])
    EXPECT_DOUBLE_EQ(m["hypervolume_share_of_reference"].get<double>(),
                     m["hypervolume"].get<double>() / rf["hypervolume"].get<double>());
  EXPECT_NE(slurp(d / "a" / "report.html").find("of the reference front"), std::string::npos);
  // The merged front's largest gap, normalized by the reference front's ideal and nadir (its
  // non-dominated points, all of them here), recomputed from front.csv.
  ASSERT_EQ(f["gap_normalization"], "reference_front");
  std::vector<std::pair<double, double>> front_pts;  // minimized
  for (const auto& [t, k] : objective_columns(d / "a" / "front.csv")) front_pts.push_back({t, -k});
  ASSERT_EQ(front_pts.size(), f["front"].size());
  const double gap = recomputed_gap(front_pts, {lo0, lo1}, {hi0, hi1}, nullptr);
  EXPECT_NEAR(f["merged_largest_gap"].get<double>(), gap, 1e-12);
  fs::remove_all(d);
}

TEST(Spmopt, ParetoStudySaysHowWellEachFrontIsFilledAndWhichMethodHasHoles) {
  // weighted_sum with 3 points cannot reach the front's non-convex stretches (it minimizes a
  // weighted sum, whose optima lie on the convex hull), so merged-front points that nnc finds
  // there lie far from all of its points: verified 0.18 normalized at most, 8 of the 97 points
  // beyond the 0.1 threshold, while every merged point lies within 0.03 of nnc's front (its 11
  // subproblems cover the whole front): both margins are wide, so the verdicts hold whatever
  // rounding or platform.
  const fs::path d = temp_dir();
  json cfg = small_pareto();
  cfg["study"]["methods"] =
      json::array({{{"name", "nnc"},
                    {"points", 11},
                    {"algorithm", {{"name", "nlopt:LD_SLSQP"}, {"max_evals", 30}}}},
                   {{"name", "weighted_sum"},
                    {"points", 3},
                    {"algorithm", {{"name", "nlopt:LD_SLSQP"}, {"max_evals", 30}}}}});
  std::ofstream(d / "p.json") << cfg.dump(1);
  const Result r =
      spmopt("run " + (d / "p.json").string() + " --threads 2 --out " + (d / "a").string());
  ASSERT_EQ(r.rc, 0) << r.err;
  const json f = json::parse(slurp(d / "a" / "front.json"));
  ASSERT_EQ(f["gap_normalization"], "merged_front");  // no reference front
  EXPECT_EQ(f["hole_threshold"].get<double>(), 0.1);
  // The merged front's largest gap, recomputed from front.csv's objective columns (minimized:
  // the second negated), normalized by the merged front's own ideal and nadir.
  std::vector<std::pair<double, double>> merged;
  for (const auto& [t, k] : objective_columns(d / "a" / "front.csv")) merged.push_back({t, -k});
  ASSERT_GE(merged.size(), 20u);
  std::pair<double, double> lo = merged[0], hi = merged[0];
  for (const auto& [a, b] : merged) {
    lo = {std::min(lo.first, a), std::min(lo.second, b)};
    hi = {std::max(hi.first, a), std::max(hi.second, b)};
  }
  std::pair<std::pair<double, double>, std::pair<double, double>> between;
  const double gap = recomputed_gap(merged, lo, hi, &between);
  EXPECT_NEAR(f["merged_largest_gap"].get<double>(), gap, 1e-12);
  const json& mb = f["merged_largest_gap_between"];
  ASSERT_EQ(mb.size(), 2u);
  EXPECT_EQ(mb[0], json::array({between.first.first, -between.first.second}));
  EXPECT_EQ(mb[1], json::array({between.second.first, -between.second.second}));
  // Each method: its front is the non-dominated set of its feasible evaluations
  // (all_evaluations.csv); its largest gap and the merged-front points farther than 0.1 from
  // it, recomputed here.
  ASSERT_EQ(f["methods"].size(), 2u);
  for (const auto& m : f["methods"]) {
    const std::string name = m["method"].get<std::string>();
    SCOPED_TRACE(name);
    std::vector<std::pair<double, double>> all;
    for (const auto& [t, k] : objective_columns(d / "a" / "all_evaluations.csv", name, true))
      all.push_back({t, -k});
    std::sort(all.begin(), all.end());
    std::vector<std::pair<double, double>> own;
    for (const auto& p : all)
      if (own.empty() || p.second < own.back().second) own.push_back(p);
    ASSERT_EQ(m["front_points"].get<std::size_t>(), own.size());
    EXPECT_NEAR(m["largest_gap"].get<double>(), recomputed_gap(own, lo, hi, nullptr), 1e-12);
    ASSERT_EQ(m["largest_gap_between"].size(), 2u);
    std::size_t holes = 0;
    double farthest = 0, tmin = 1e300, tmax = -1e300;
    for (const auto& p : merged) {
      double near = 1e300;
      for (const auto& q : own)
        near = std::min(near, std::hypot((p.first - q.first) / (hi.first - lo.first),
                                         (p.second - q.second) / (hi.second - lo.second)));
      if (near > 0.1) {
        ++holes;
        farthest = std::max(farthest, near);
        tmin = std::min(tmin, p.first);
        tmax = std::max(tmax, p.first);
      }
    }
    if (name.rfind("nnc", 0) == 0) {
      EXPECT_EQ(holes, 0u);
      EXPECT_TRUE(m["holes"].is_null()) << m["holes"].dump();
      EXPECT_EQ(r.out.find("WARNING: " + name), std::string::npos) << r.out;
    } else {
      ASSERT_GE(holes, 3u);  // the weak method
      ASSERT_TRUE(m["holes"].is_object()) << m.dump();
      EXPECT_EQ(m["holes"]["count"].get<std::size_t>(), holes);
      EXPECT_NEAR(m["holes"]["largest_distance"].get<double>(), farthest, 1e-12);
      EXPECT_EQ(m["holes"]["range"][0], json::array({tmin, tmax}));
      EXPECT_NE(r.out.find("WARNING: " + name + ": its front misses " + std::to_string(holes) +
                           " of the " + std::to_string(merged.size()) + " merged-front points"),
                std::string::npos)
          << r.out;
      EXPECT_NE(slurp(d / "a" / "report.html")
                    .find("</b> misses " + std::to_string(holes) +
                          " points of the merged front with peak_torque_Nm between"),
                std::string::npos);
    }
  }
  EXPECT_NE(slurp(d / "a" / "report.html").find("<th>largest gap</th>"), std::string::npos);
  // The same on one thread.
  ASSERT_EQ(
      spmopt("run " + (d / "p.json").string() + " --quiet --threads 1 --out " + (d / "b").string())
          .rc,
      0);
  const json g = json::parse(slurp(d / "b" / "front.json"));
  for (const char* k : {"merged_largest_gap", "merged_largest_gap_between", "gap_normalization"})
    EXPECT_EQ(f[k], g[k]) << k;
  for (std::size_t i = 0; i < 2; ++i)
    for (const char* k : {"largest_gap", "largest_gap_between", "holes"})
      EXPECT_EQ(f["methods"][i][k], g["methods"][i][k]) << i << " " << k;
  fs::remove_all(d);
}

TEST(Spmopt, AReferenceFrontOfAnotherProblemGivesNoShareAndSaysWhy) {
  // A small study with a reference front stamped with another problem's hash: a warning in the
  // log, front.json and the report; the reference point is the merged front's padded nadir and
  // no share of the reference is given. The same file without the stamp is used.
  const fs::path d = temp_dir();
  const std::string rows = "peak_torque_Nm,mean_inverse_cond\n3,0.45\n20,0.7\n";
  std::ofstream(d / "other.csv") << "# problem_hash: 0000000000000000\n" << rows;
  std::ofstream(d / "plain.csv") << rows;
  json cfg = small_pareto();
  cfg["study"]["reference_front"] = (d / "other.csv").string();
  std::ofstream(d / "other.json") << cfg.dump(1);
  cfg["study"]["reference_front"] = (d / "plain.csv").string();
  std::ofstream(d / "plain.json") << cfg.dump(1);
  const Result r = spmopt("run " + (d / "other.json").string() + " --out " + (d / "a").string());
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("WARNING: the reference front " + (d / "other.csv").string() +
                       " was made for another problem (its problem_hash 0000000000000000"),
            std::string::npos)
      << r.out;
  const json f = json::parse(slurp(d / "a" / "front.json"));
  EXPECT_EQ(f["reference_point_source"], "nadir of the merged front padded by 10%");
  EXPECT_FALSE(f["reference_front"]["warning"].is_null());
  EXPECT_TRUE(f["reference_front"]["merged_share"].is_null());
  for (const auto& m : f["methods"]) EXPECT_TRUE(m["hypervolume_share_of_reference"].is_null());
  EXPECT_NE(slurp(d / "a" / "report.html").find("was made for another problem"), std::string::npos);
  const Result p = spmopt("run " + (d / "plain.json").string() + " --out " + (d / "b").string());
  ASSERT_EQ(p.rc, 0) << p.err;
  const json g = json::parse(slurp(d / "b" / "front.json"));
  EXPECT_EQ(g["reference_point_source"], "nadir of the reference front padded by 10%");
  EXPECT_TRUE(g["reference_front"]["warning"].is_null());
  EXPECT_TRUE(g["reference_front"]["problem_hash"].is_null());
  EXPECT_GT(g["reference_front"]["merged_share"].get<double>(), 0.0);
  fs::remove_all(d);
}

TEST(Spmopt, CompareWithoutIsTheSameStudyWithoutTheBoundAndItsNumbersAddUp) {
  // A small Pareto study bounding the link clearance (8 deg, nested links), with
  // compare_without: the comparison's front is exactly the front of the same config without
  // that bound (same methods, seeds and evaluations), each of its designs is flagged by whether
  // it meets the bound, and the hypervolumes and levels reported are those of the two fronts.
  const fs::path d = temp_dir();
  json cfg = small_pareto();
  cfg["design"]["link_layers"] = "nested";
  json without = cfg;
  cfg["study"]["constraints"].push_back({{"metric", "link_clearance_deg"}, {"min", 8}});
  cfg["study"]["compare_without"] = {"link_clearance_deg"};
  std::ofstream(d / "with.json") << cfg.dump(1);
  std::ofstream(d / "without.json") << without.dump(1);
  const Result r =
      spmopt("run " + (d / "with.json").string() + " --threads 2 --out " + (d / "a").string());
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("without link_clearance_deg >= 8:"), std::string::npos) << r.out;
  const Result r2 =
      spmopt("run " + (d / "without.json").string() + " --threads 1 --out " + (d / "b").string());
  ASSERT_EQ(r2.rc, 0) << r2.err;
  const json f = json::parse(slurp(d / "a" / "front.json"));
  const json g = json::parse(slurp(d / "b" / "front.json"));
  const json& c = f["comparison"];
  EXPECT_EQ(c["dropped"], json::array({"link_clearance_deg >= 8"}));
  // The study's own front meets the bound (to the relative constraint_tol, 1e-6).
  for (const auto& p : f["front"])
    EXPECT_GE(p["metrics"]["link_clearance_deg"].get<double>(), 8 * (1 - 1e-6));
  // The comparison's front is the unconstrained study's, design for design.
  ASSERT_EQ(c["front"].size(), g["front"].size());
  ASSERT_GE(c["front"].size(), 5u);
  std::size_t meeting = 0;
  for (std::size_t k = 0; k < g["front"].size(); ++k) {
    EXPECT_EQ(c["front"][k]["objectives"], g["front"][k]["objectives"]) << k;
    EXPECT_EQ(c["front"][k]["design"], g["front"][k]["design"]) << k;
    const double cl = c["front"][k]["metrics"]["link_clearance_deg"].get<double>();
    const bool meets = c["front"][k]["meets_dropped_constraints"].get<bool>();
    meeting += meets;
    if (std::abs(cl - 8) > 1e-5) {
      EXPECT_EQ(meets, cl > 8) << k << " " << cl;
    }
  }
  EXPECT_EQ(c["front_points_meeting_dropped"].get<std::size_t>(), meeting);
  EXPECT_LT(meeting, c["front"].size());  // the bound is active: some optima collide
  // Hypervolumes of the two fronts against the reported reference point, recomputed here
  // (objectives: min peak torque, max mean 1/kappa, so the second is negated). Only the order of
  // the sums may differ: 1e-12 relative.
  auto minimized = [](const json& front) {
    std::vector<optim::ObjectiveVector> v;
    for (const auto& p : front)
      v.push_back({p["objectives"][0].get<double>(), -p["objectives"][1].get<double>()});
    return v;
  };
  const optim::ObjectiveVector ref = {c["reference_point"][0].get<double>(),
                                      -c["reference_point"][1].get<double>()};
  const auto fw = minimized(f["front"]), fo = minimized(c["front"]);
  const double hw = optim::hypervolume(fw, ref), ho = optim::hypervolume(fo, ref);
  EXPECT_NEAR(c["hypervolume_with"].get<double>(), hw, 1e-12 * hw);
  EXPECT_NEAR(c["hypervolume_without"].get<double>(), ho, 1e-12 * ho);
  // The reference point is the nadir of both fronts together padded by 10%: every point of
  // either front is inside it.
  for (const auto* fr : {&fw, &fo})
    for (const auto& p : *fr) EXPECT_TRUE(p[0] < ref[0] && p[1] < ref[1]);
  // Levels: the best peak torque among designs with mean 1/kappa at least the level.
  ASSERT_EQ(c["levels"].size(), 5u);
  for (const auto& l : c["levels"]) {
    const double level = l["level"].get<double>();
    auto best = [&](const std::vector<optim::ObjectiveVector>& fr) {
      double b = std::numeric_limits<double>::infinity();
      for (const auto& p : fr)
        if (-p[1] >= level) b = std::min(b, p[0]);
      return b;
    };
    EXPECT_EQ(l["with"].get<double>(), best(fw));
    if (l["without"].is_null()) {
      EXPECT_TRUE(std::isinf(best(fo)));
    } else {
      EXPECT_EQ(l["without"].get<double>(), best(fo));
    }
  }
  EXPECT_EQ(c["best_with"][0].get<double>(), c["levels"][0]["with"].get<double>());
  const std::string html = slurp(d / "a" / "report.html");
  EXPECT_NE(html.find("<h2>Without link_clearance_deg &gt;= 8</h2>"), std::string::npos);
  EXPECT_NE(html.find("front without link_clearance_deg"), std::string::npos);  // in the plot
  // Without the bound, the report marks the colliding designs in the plot and the table.
  const std::string plain = slurp(d / "b" / "report.html");
  EXPECT_NE(plain.find("links closer than 5 deg"), std::string::npos);
  EXPECT_EQ(g.find("comparison"), g.end());
  fs::remove_all(d);
}

TEST(Spmopt, ThreeObjectiveParetoStudyDrawsTheThreeProjections) {
  const fs::path d = temp_dir();
  json cfg = small_pareto();
  cfg["study"]["objectives"] = json::array({{{"metric", "peak_torque_Nm"}, {"sense", "min"}},
                                            {{"metric", "moving_mass_kg"}, {"sense", "min"}},
                                            {{"metric", "mean_inverse_cond"}, {"sense", "max"}}});
  cfg["study"]["variables"]["radius_m"] = {0.5, 1.5};
  std::ofstream(d / "p.json") << cfg.dump(1);
  const Result r =
      spmopt("run " + (d / "p.json").string() + " --quiet --out " + (d / "a").string());
  ASSERT_EQ(r.rc, 0) << r.err;
  const std::string html = slurp(d / "a" / "report.html");
  for (const char* t :
       {"peak_torque_Nm against moving_mass_kg", "peak_torque_Nm against mean_inverse_cond",
        "moving_mass_kg against mean_inverse_cond"})
    EXPECT_NE(html.find(t), std::string::npos) << t;
  const json f = json::parse(slurp(d / "a" / "front.json"));
  EXPECT_EQ(f["front"][0]["objectives"].size(), 3u);
  // Three objectives: the largest gap is the largest nearest-neighbour distance, normalized by
  // the merged front's ideal and nadir (a sign does not change a distance), recomputed here.
  std::vector<std::vector<double>> pts;
  for (const auto& p : f["front"]) pts.push_back(p["objectives"].get<std::vector<double>>());
  ASSERT_GE(pts.size(), 2u);
  std::vector<double> lo = pts[0], hi = pts[0];
  for (const auto& p : pts)
    for (std::size_t i = 0; i < 3; ++i)
      lo[i] = std::min(lo[i], p[i]), hi[i] = std::max(hi[i], p[i]);
  double gap = 0;
  for (const auto& p : pts) {
    double near = 1e300;
    for (const auto& q : pts)
      if (&p != &q)
        near = std::min(near,
                        std::hypot((p[0] - q[0]) / (hi[0] - lo[0]), (p[1] - q[1]) / (hi[1] - lo[1]),
                                   (p[2] - q[2]) / (hi[2] - lo[2])));
    gap = std::max(gap, near);
  }
  EXPECT_EQ(f["gap_normalization"], "merged_front");
  EXPECT_NEAR(f["merged_largest_gap"].get<double>(), gap, 1e-12);
  fs::remove_all(d);
}

TEST(Spmopt, CommandLine) {
  Result r = spmopt("--version");
  EXPECT_EQ(r.rc, 0);
  EXPECT_NE(r.out.find(SPM_VERSION), std::string::npos);
  r = spmopt("--help");
  EXPECT_EQ(r.rc, 0);
  EXPECT_NE(r.out.find("validate"), std::string::npos);
  EXPECT_EQ(spmopt("").rc, 2);                   // no subcommand
  EXPECT_EQ(spmopt("run").rc, 2);                // no config
  EXPECT_EQ(spmopt("frobnicate x.json").rc, 2);  // unknown subcommand
  EXPECT_EQ(spmopt("run " + kConfigs + "/paper_baseline.json --threads -3").rc, 2);
  EXPECT_EQ(spmopt("run " + kConfigs + "/paper_baseline.json --threads 100000").rc, 2);
  EXPECT_EQ(spmopt("run /nonexistent.json").rc, 2);
  EXPECT_EQ(spmopt("validate " + kConfigs + "/atlas_alpha1_alpha2.json").rc, 0);
}

}  // namespace
}  // namespace spm::studies
