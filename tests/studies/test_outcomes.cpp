// End-to-end: studies on trajectories through the home pose, and outcomes told as they are
// (failed starts, methods of mostly faults, caps), plausibility warnings, quaternion CSVs and
// the paper-findings section.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "cli_util.hpp"

namespace spm::studies {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using test::Result;
using test::slurp;
using test::spmopt;
using test::temp_dir;

const std::string kConfigs = SPM_CONFIGS_DIR;

/// One integer column of the store's first row for `sql`.
long long store_int(const fs::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sql;
  long long v = -1;
  if (st && sqlite3_step(st) == SQLITE_ROW) v = sqlite3_column_int64(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(h);
  return v;
}

/// The motion: phi = 0.3 sin(1.5 t) on [0, 2] s, psi = delta = 0 (home at t = 0).
json through_home_trajectory() {
  auto zero = json{{"fn", "sin"}, {"amplitude_rad", 0.0}, {"omega_rad_per_s", 1.0}};
  return {{"kind", "harmonic_zxz"},
          {"t_start_s", 0.0},
          {"t_end_s", 2.0},
          {"dt_s", 0.01},
          {"psi", zero},
          {"phi", {{"fn", "sin"}, {"amplitude_rad", 0.3}, {"omega_rad_per_s", 1.5}}},
          {"delta", zero}};
}

TEST(Outcomes, GradientStudiesThroughTheHomePoseImproveOnTheirStartWithoutFaults) {
  const fs::path d = temp_dir();
  for (const char* algo : {"nlopt:LD_SLSQP", "ipopt"}) {
    SCOPED_TRACE(algo);
    json cfg = json::parse(slurp(kConfigs + "/optimize_rms_torque.json"));
    cfg["design"]["radius_m"] = 0.1;
    cfg["trajectory"] = through_home_trajectory();
    cfg["study"]["variables"].erase("proximal_density_kg_per_m");
    cfg["study"]["algorithm"] = {{"name", algo}, {"max_evals", 60}, {"starts", 1}, {"seed", 1}};
    std::ofstream(d / "o.json") << cfg.dump(1);
    const fs::path out = d / (std::string("o") + (algo[0] == 'i' ? "i" : "s"));
    const Result r = spmopt("run " + (d / "o.json").string() + " --out " + out.string());
    ASSERT_EQ(r.rc, 0) << r.err;
    EXPECT_NE(r.out.find("1 start, 0 failed"), std::string::npos) << r.out;
    const json res = json::parse(slurp(out / "result.json"));
    EXPECT_EQ(res["failed_starts"].get<int>(), 0);
    EXPECT_TRUE(res["starts"][0]["success"].get<bool>()) << res["starts"][0].dump();
    // Before the fix: SLSQP 0% better with 59 NaN designs, Ipopt no feasible design at all.
    EXPECT_GT(res["improvement_relative"].get<double>(), 0.5);
    EXPECT_EQ(res["faults"]["evaluations_recorded"].get<long long>(),
              store_int(out / "study.sqlite", "select count(*) from evaluations"));
    EXPECT_EQ(store_int(out / "study.sqlite",
                        "select count(*) from evaluations where failure = 'non_finite'"),
              0);
  }
  fs::remove_all(d);
}

TEST(Outcomes, AStartThatNeverReachedAFeasibleDesignIsFailedEverywhere) {
  const fs::path d = temp_dir();
  json op = json::parse(slurp(kConfigs + "/optimize_rms_torque.json"));
  op["study"]["constraints"] = {{{"metric", "max_cond"}, {"max", 1.0}}};  // unreachable
  op["study"]["algorithm"]["max_evals"] = 30;
  op["study"]["algorithm"]["starts"] = 2;
  std::ofstream(d / "opt.json") << op.dump(1);
  const Result r = spmopt("run " + (d / "opt.json").string() + " --out " + (d / "c").string());
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("2 starts, 2 failed"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("start 0 FAILED"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("no feasible design in its"), std::string::npos) << r.out;
  const json res = json::parse(slurp(d / "c" / "result.json"));
  EXPECT_EQ(res["failed_starts"].get<int>(), 2);
  for (const auto& s : res["starts"]) {
    EXPECT_TRUE(s["failed"].get<bool>());
    EXPECT_FALSE(s["success"].get<bool>());
    EXPECT_EQ(s["error"].get<std::string>().rfind("no feasible design in its", 0), 0u);
  }
  EXPECT_NE(slurp(d / "c" / "report.html").find("no feasible design in its"), std::string::npos);
  fs::remove_all(d);
}

TEST(Outcomes, AParetoMethodOfMostlyFaultsIsFlaggedAndItsShareIsNotShown) {
  // phi = 0 throughout: the split is undefined at every sample, so an objective of the split
  // (the gravity term's RMS) is a fault at every design; a second method on a defined pair of
  // objectives is sound.
  const fs::path d = temp_dir();
  json cfg = json::parse(slurp(kConfigs + "/paper_pareto.json"));
  cfg["study"].erase("reference_front");  // a path relative to configs/, of another problem
  cfg["trajectory"]["dt_s"] = 0.05;
  cfg["trajectory"]["phi"]["amplitude_rad"] = 0.0;
  cfg["study"]["objectives"] = {{{"metric", "rms_tau_grav_Nm"}, {"sense", "min"}},
                                {{"metric", "mean_inverse_cond"}, {"sense", "max"}}};
  cfg["study"]["methods"] =
      json::array({{{"name", "epsilon_constraint"},
                    {"points", 3},
                    {"algorithm", {{"name", "nlopt:LN_COBYLA"}, {"max_evals", 15}}}}});
  std::ofstream(d / "p.json") << cfg.dump(1);
  const Result r = spmopt("run " + (d / "p.json").string() + " --out " + (d / "a").string());
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("WARNING: epsilon_constraint (nlopt:LN_COBYLA): "), std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("share not shown"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("% of the merged front's"), std::string::npos) << r.out;
  const json f = json::parse(slurp(d / "a" / "front.json"));
  const json& m = f["methods"][0];
  EXPECT_EQ(m["faults"].get<std::size_t>(), m["evaluations"].get<std::size_t>());
  EXPECT_GT(m["evaluations"].get<std::size_t>(), 0u);
  EXPECT_TRUE(m["hypervolume_ratio_to_merged"].is_null());
  EXPECT_NE(m["warning"].get<std::string>().find("evaluations are faults"), std::string::npos);
  const std::string html = slurp(d / "a" / "report.html");
  EXPECT_NE(html.find("not shown"), std::string::npos);
  EXPECT_NE(html.find("evaluations are faults"), std::string::npos);
  fs::remove_all(d);
}

TEST(Outcomes, AnchorStartsAreConfigurableAndMaxEvalsIsAHardCap) {
  const fs::path d = temp_dir();
  json cfg = json::parse(slurp(kConfigs + "/paper_pareto.json"));
  cfg["study"].erase("reference_front");  // a path relative to configs/, of another problem
  cfg["trajectory"]["dt_s"] = 0.05;
  const int cap = 25;
  cfg["study"]["methods"] =
      json::array({{{"name", "epsilon_constraint"},
                    {"points", 3},
                    {"anchor_starts", 2},
                    {"algorithm", {{"name", "nlopt:LN_COBYLA"}, {"max_evals", cap}}}},
                   {{"name", "nnc"},
                    {"points", 3},
                    {"algorithm", {{"name", "nlopt:LD_SLSQP"}, {"max_evals", cap}}}}});
  std::ofstream(d / "p.json") << cfg.dump(1);
  const Result r =
      spmopt("run " + (d / "p.json").string() + " --quiet --out " + (d / "a").string());
  ASSERT_EQ(r.rc, 0) << r.err;
  const fs::path db = d / "a" / "study.sqlite";
  // Every solver run of every method, anchors included, within its max_evals.
  EXPECT_LE(store_int(db, "select max(c) from (select count(*) c from evaluations group by task)"),
            cap);
  // Two starts for each anchor of method 0; the default, starts_per_point + 3 = 4, for method 1.
  EXPECT_EQ(store_int(db,
                      "select count(distinct task) from evaluations where task like 'method 0 "
                      "%/anchor 0/start %'"),
            2);
  EXPECT_EQ(store_int(db,
                      "select count(distinct task) from evaluations where task like 'method 1 "
                      "%/anchor 0/start %'"),
            4);
  const json f = json::parse(slurp(d / "a" / "front.json"));
  EXPECT_EQ(f["methods"][0]["anchor_starts"].get<int>(), 2);
  EXPECT_EQ(f["methods"][1]["anchor_starts"].get<int>(), 4);
  EXPECT_EQ(f["config"]["study"]["methods"][1]["anchor_starts"].get<int>(), 4);
  fs::remove_all(d);
}

TEST(Outcomes, PlausibilityWarningsAreShownAndRecordedButNotRefused) {
  const fs::path d = temp_dir();
  // A realistic config says nothing.
  Result v = spmopt("validate " + kConfigs + "/paper_realistic.json");
  ASSERT_EQ(v.rc, 0) << v.err;
  EXPECT_EQ(v.err, "");
  json cfg = json::parse(slurp(kConfigs + "/paper_realistic.json"));
  cfg["design"]["beta_deg"] = 0.8;                    // radians?
  cfg["design"]["radius_m"] = 150;                    // millimetres?
  cfg["design"]["proximal_density_kg_per_m"] = 2700;  // a volume density
  cfg["design"]["platform_density_kg_per_m3"] = 2.7;  // g/cm^3
  cfg["trajectory"]["psi"]["amplitude_rad"] = 30;     // degrees?
  std::ofstream(d / "w.json") << cfg.dump(1);
  v = spmopt("validate " + (d / "w.json").string());
  EXPECT_EQ(v.rc, 0) << v.err;
  for (const char* s :
       {"warning: /design/beta_deg: 0.8 degrees is under 3 degrees",
        "warning: /design/radius_m: 150 m", "warning: /design/proximal_density_kg_per_m: 2700",
        "warning: /design/platform_density_kg_per_m3: 2.7",
        "warning: /trajectory/psi/amplitude_rad"})
    EXPECT_NE(v.err.find(s), std::string::npos) << s << "\n" << v.err;
  // Recorded in the summary; a CSV in milliseconds is warned of too.
  std::ofstream csv(d / "ms.csv");
  csv << "t_s,psi_rad,phi_rad,delta_rad\n";
  for (int k = 0; k <= 200; ++k)
    csv << 10 * k << ",0," << 0.2 * std::sin(0.001 * 10 * k) + 0.1 << ",0\n";
  csv.close();
  json c2 = json::parse(slurp(kConfigs + "/paper_realistic.json"));
  c2["design"]["radius_m"] = 8;
  c2["trajectory"] = {{"kind", "csv"}, {"file", "ms.csv"}, {"dt_s", 20}};
  std::ofstream(d / "e.json") << c2.dump(1);
  const Result r = spmopt("run " + (d / "e.json").string() + " --out " + (d / "e").string());
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.err.find("the times look like milliseconds"), std::string::npos) << r.err;
  const json sum = json::parse(slurp(d / "e" / "summary.json"));
  std::set<std::string> paths;
  for (const auto& w : sum["warnings"]) paths.insert(w["path"].get<std::string>());
  EXPECT_EQ(paths, (std::set<std::string>{"/design/radius_m", "/trajectory/file"}));
  EXPECT_NE(slurp(d / "e" / "report.html").find("Warnings on the config"), std::string::npos);
  fs::remove_all(d);
}

TEST(Outcomes, QuaternionCsvGivesTheTorquesOfTheEulerCsvOfTheSameMotionThroughHome) {
  // phi = 0.3 sin(1.5 t) about the base x axis (psi = delta = 0): Euler angles (0, phi, 0) and
  // the unit quaternion (cos(phi/2), sin(phi/2), 0, 0), both sampled every 5 ms.
  const fs::path d = temp_dir();
  std::ofstream e(d / "euler.csv"), q(d / "quat.csv");
  e.precision(17);
  q.precision(17);
  e << "t_s,psi_rad,phi_rad,delta_rad\n";
  q << "t_s,qw,qx,qy,qz\n";
  for (int k = 0; k <= 400; ++k) {
    const double t = 0.005 * k, phi = 0.3 * std::sin(1.5 * t);
    e << t << ",0," << phi << ",0\n";
    q << t << "," << std::cos(phi / 2) << "," << std::sin(phi / 2) << ",0,0\n";
  }
  e.close();
  q.close();
  json cfg = json::parse(slurp(kConfigs + "/paper_realistic.json"));
  json m[2];
  for (int k = 0; k < 2; ++k) {
    cfg["trajectory"] = {{"kind", k ? "csv_quaternion" : "csv"},
                         {"file", k ? "quat.csv" : "euler.csv"},
                         {"dt_s", 0.01}};
    std::ofstream(d / "c.json") << cfg.dump(1);
    const fs::path out = d / ("o" + std::to_string(k));
    const Result r = spmopt("run " + (d / "c.json").string() + " --quiet --out " + out.string());
    ASSERT_EQ(r.rc, 0) << r.err;
    const json sum = json::parse(slurp(out / "summary.json"));
    ASSERT_TRUE(sum["feasible"].get<bool>());
    m[k] = sum["metrics"];
  }
  // Two cubic splines of different functions of t, knots 5 ms apart: positions agree to
  // O(h^4 f'''') ~ 1e-11, accelerations to O(h^2 f'''') ~ 1e-5 relative. 1e-4 leaves margin.
  for (const char* key : {"peak_torque_Nm", "rms_torque_Nm", "energy_J"})
    EXPECT_NEAR(m[1][key].get<double>(), m[0][key].get<double>(),
                1e-4 * std::abs(m[0][key].get<double>()))
        << key;
  EXPECT_NEAR(m[1]["max_cond"].get<double>(), m[0]["max_cond"].get<double>(), 1e-9);
  fs::remove_all(d);
}

TEST(Outcomes, PaperFindingsOnlyForThePaperCaseOrWhenAsked) {
  const fs::path d = temp_dir();
  auto run = [&](const json& cfg, const std::string& name) {
    std::ofstream(d / (name + ".json")) << cfg.dump(1);
    const Result r =
        spmopt("run " + (d / (name + ".json")).string() + " --quiet --out " + (d / name).string());
    EXPECT_EQ(r.rc, 0) << r.err;
    return std::make_pair(json::parse(slurp(d / name / "summary.json")),
                          slurp(d / name / "report.html"));
  };
  json cfg = json::parse(slurp(kConfigs + "/paper_baseline.json"));
  auto [s0, h0] = run(cfg, "paper");
  EXPECT_TRUE(s0.contains("paper_findings"));
  EXPECT_NE(h0.find("Paper findings"), std::string::npos);
  EXPECT_TRUE(s0["config"]["report"]["paper_findings"].get<bool>());
  cfg["design"]["beta_deg"] = 50;  // the user's design: no findings unless asked
  auto [s1, h1] = run(cfg, "mine");
  EXPECT_FALSE(s1.contains("paper_findings"));
  EXPECT_EQ(h1.find("Paper findings"), std::string::npos);
  EXPECT_FALSE(s1["config"]["report"]["paper_findings"].get<bool>());
  cfg["report"] = {{"paper_findings", true}};
  auto [s2, h2] = run(cfg, "asked");
  EXPECT_TRUE(s2.contains("paper_findings"));
  EXPECT_NE(h2.find("Paper findings"), std::string::npos);
  fs::remove_all(d);
}

}  // namespace
}  // namespace spm::studies
