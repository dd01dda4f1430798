// The study store and its guarantees: a study killed (SIGKILL) at random instants and resumed
// gives exactly the outputs of an uninterrupted run; SIGINT and SIGTERM stop cleanly with a
// consistent store and partial outputs; a folder holding a study is never mixed into; a resume
// against a changed config is refused with what changed; the store's tables are what
// docs/STORE.md says.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <chrono>
#include <cmath>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <thread>

#include "cli_util.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/store.hpp"

namespace spm::test {
namespace {

using json = nlohmann::json;
const std::string kConfigs = SPM_CONFIGS_DIR;

/// What may differ between an interrupted-and-resumed run and an uninterrupted one: times, the
/// thread count, and the store's account of the runs. Everything else must be identical.
json strip_run_facts(const json& j) {
  if (j.is_object()) {
    json o = json::object();
    for (auto it = j.begin(); it != j.end(); ++it) {
      static const std::set<std::string> skip = {"wall_time_s", "seconds", "store"};
      if (!skip.count(it.key())) o[it.key()] = strip_run_facts(it.value());
    }
    return o;
  }
  if (j.is_array()) {
    json a = json::array();
    for (const auto& v : j) a.push_back(strip_run_facts(v));
    return a;
  }
  return j;
}

/// Removes a test's folder, or keeps it (and says where) when the test failed.
void keep_on_failure(const fs::path& d) {
  if (::testing::Test::HasFailure())
    std::cerr << "kept for inspection: " << d << "\n";
  else
    fs::remove_all(d);
}

/// A small optimize study (about a second): COBYLA from 10 starts.
fs::path optimize_config(const fs::path& d) {
  json cfg = json::parse(slurp(kConfigs + "/optimize_rms_torque.json"));
  cfg["study"]["algorithm"]["starts"] = 10;
  cfg["study"]["algorithm"]["max_evals"] = 500;
  std::ofstream(d / "optimize.json") << cfg.dump(1);
  return d / "optimize.json";
}

/// A small Pareto study with every kind of task: concurrent derivative-free subproblems,
/// gradient-based ones (epigraph form, recomputed on resume), Ipopt's (one at a time), NSGA-II.
fs::path pareto_config(const fs::path& d) {
  json cfg = json::parse(slurp(kConfigs + "/paper_pareto.json"));
  cfg["study"]["methods"] = json::array(
      {{{"name", "epsilon_constraint"},
        {"points", 9},
        {"algorithm", {{"name", "nlopt:LN_COBYLA"}, {"max_evals", 60}}}},
       {{"name", "nnc"},
        {"points", 7},
        {"algorithm", {{"name", "nlopt:LD_SLSQP"}, {"max_evals", 15}}}},
       {{"name", "nnc"}, {"points", 2}, {"algorithm", {{"name", "ipopt"}, {"max_evals", 8}}}},
       {{"name", "nsga2"}, {"population", 16}, {"generations", 12}, {"seed", 3}}});
  std::ofstream(d / "pareto.json") << cfg.dump(1);
  return d / "pareto.json";
}

/// Files that must be identical, and JSON files that must be identical but for run facts.
struct Outputs {
  std::vector<std::string> exact, json_files;
};

void expect_same_outputs(const fs::path& a, const fs::path& b, const Outputs& o) {
  for (const auto& f : o.exact) {
    ASSERT_TRUE(fs::exists(b / f)) << f;
    EXPECT_TRUE(slurp(a / f) == slurp(b / f)) << f << " differs";
  }
  for (const auto& f : o.json_files) {
    const json ja = strip_run_facts(json::parse(slurp(a / f)));
    const json jb = strip_run_facts(json::parse(slurp(b / f)));
    EXPECT_EQ(ja, jb) << f << ": " << json::diff(ja, jb).dump().substr(0, 2000);
  }
}

double run_seconds(const std::vector<std::string>& args, const fs::path& log, int* rc) {
  const auto t0 = std::chrono::steady_clock::now();
  SpmoptProcess p(args, log);
  *rc = p.wait();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Runs the study once uninterrupted, then again into another folder killed with SIGKILL at
/// random instants (each resumed), then resumed to the end: the outputs must be the same.
void kill_and_resume(const fs::path& config, const Outputs& outputs, int kills) {
  const fs::path d = config.parent_path();
  int rc = 0;
  const double t_full = run_seconds(
      {"run", config.string(), "--quiet", "--out", (d / "full").string()}, d / "full.log", &rc);
  ASSERT_EQ(rc, 0) << slurp(d / "full.log");
  std::random_device rd;
  const unsigned seed = rd();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> when(0.05, 0.9);
  std::string trace = "random seed " + std::to_string(seed) + ", full run " +
                      std::to_string(t_full) + " s; kills after";
  // Each kill lands within the part of the study that is left, so later ones still interrupt;
  // a first run that ends before its kill (the machine got faster) is started again, sooner.
  int killed = 0;
  double shrink = 1;
  for (int attempt = 0; killed < kills && attempt < 12; ++attempt) {
    std::vector<std::string> args = {
        "run",   config.string(),         "--quiet",
        "--out", (d / "killed").string(), killed == 0 ? "--force" : "--resume"};
    SpmoptProcess p(args, d / "killed.log");
    const double at = shrink * when(rng) * t_full / (killed + 1);
    trace += " " + std::to_string(at) + " s";
    std::this_thread::sleep_for(std::chrono::duration<double>(at));
    p.signal(SIGKILL);
    const int r = p.wait();
    ASSERT_TRUE(r == -SIGKILL || r == 0) << r << ": " << slurp(d / "killed.log");
    if (r == -SIGKILL) {
      ++killed;
      trace += " (killed)";
    } else if (killed == 0) {
      shrink *= 0.5;
      trace += " (finished first)";
    } else {
      break;  // the study finished: nothing left to interrupt
    }
  }
  SCOPED_TRACE(trace);
  EXPECT_GE(killed, 1) << "no kill landed while the study ran";
  const double t_resume =
      run_seconds({"run", config.string(), "--quiet", "--resume", "--out", (d / "killed").string()},
                  d / "resume.log", &rc);
  ASSERT_EQ(rc, 0) << slurp(d / "resume.log");
  (void)t_resume;
  expect_same_outputs(d / "full", d / "killed", outputs);
}

TEST(Store, OptimizeResumedAfterSigkillAtRandomInstantsEqualsAnUninterruptedRun) {
  const fs::path d = temp_dir();
  kill_and_resume(optimize_config(d), {{"history.csv"}, {"result.json"}}, 3);
  keep_on_failure(d);
}

TEST(Store, ParetoResumedAfterSigkillAtRandomInstantsEqualsAnUninterruptedRun) {
  const fs::path d = temp_dir();
  kill_and_resume(pareto_config(d), {{"front.csv", "all_evaluations.csv"}, {"front.json"}}, 3);
  keep_on_failure(d);
}

TEST(Store, SweepResumedAfterSigkillAtRandomInstantsEqualsAnUninterruptedRun) {
  const fs::path d = temp_dir();
  json cfg = json::parse(slurp(kConfigs + "/atlas_alpha1_alpha2.json"));
  for (auto& [key, axis] : cfg["study"]["vary"].items()) axis["steps"] = 61;
  std::ofstream(d / "sweep.json") << cfg.dump(1);
  kill_and_resume(d / "sweep.json", {{"sweep.csv"}, {"summary.json"}}, 2);
  keep_on_failure(d);
}

/// Rows of a query on the store, as text.
std::vector<std::vector<std::string>> query(const fs::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  EXPECT_EQ(sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr), SQLITE_OK) << sqlite3_errmsg(h);
  std::vector<std::vector<std::string>> rows;
  while (st && sqlite3_step(st) == SQLITE_ROW) {
    std::vector<std::string> r;
    for (int c = 0; c < sqlite3_column_count(st); ++c) {
      const unsigned char* t = sqlite3_column_text(st, c);
      r.push_back(t ? reinterpret_cast<const char*>(t) : "NULL");
    }
    rows.push_back(r);
  }
  sqlite3_finalize(st);
  sqlite3_close(h);
  return rows;
}

/// The first column of the first row of a query, as a double (exact: no text conversion).
double query_double(const fs::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  EXPECT_EQ(sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  double v = std::nan("");
  if (sqlite3_prepare_v2(h, sql.c_str(), -1, &st, nullptr) == SQLITE_OK &&
      sqlite3_step(st) == SQLITE_ROW)
    v = sqlite3_column_double(st, 0);
  sqlite3_finalize(st);
  sqlite3_close(h);
  return v;
}

/// Waits until the store records its first finished task (the study is well under way): up to
/// 12 s, scaled under sanitizers (an Ipopt start alone takes longer than that under TSan).
void wait_for_a_finished_task(const fs::path& db) {
  for (int i = 0; i < 600 * SPM_TEST_TIME_SCALE; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (!fs::exists(db)) continue;
    sqlite3* h = nullptr;
    if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
      sqlite3_stmt* st = nullptr;
      bool done = false;
      if (sqlite3_prepare_v2(h, "SELECT COUNT(*) FROM tasks", -1, &st, nullptr) == SQLITE_OK &&
          sqlite3_step(st) == SQLITE_ROW)
        done = sqlite3_column_int(st, 0) > 0;
      sqlite3_finalize(st);
      sqlite3_close(h);
      if (done) return;
    }
  }
  FAIL() << "no task finished within " << 12 * SPM_TEST_TIME_SCALE << " s";
}

TEST(Store, SigintAndSigtermStopCleanlyWithAConsistentStoreAndPartialOutputs) {
  const fs::path d = temp_dir();
  const fs::path config = optimize_config(d);
  int rc = 0;
  run_seconds({"run", config.string(), "--quiet", "--out", (d / "full").string()}, d / "full.log",
              &rc);
  ASSERT_EQ(rc, 0);
  for (const auto& [sig, code, name] :
       {std::tuple{SIGINT, 130, "SIGINT"}, {SIGTERM, 143, "SIGTERM"}}) {
    SCOPED_TRACE(name);
    const fs::path out = d / name;
    SpmoptProcess p({"run", config.string(), "--out", out.string()}, d / "stopped.log");
    wait_for_a_finished_task(out / "study.sqlite");
    // Meanwhile, a second spmopt into the same folder is refused, even with --resume.
    const Result second = spmopt("run " + config.string() + " --resume --out " + out.string());
    EXPECT_EQ(second.rc, 2);
    EXPECT_NE(second.err.find("another spmopt is running a study in"), std::string::npos)
        << second.err;
    p.signal(sig);
    const int r = p.wait();
    const std::string log = slurp(d / "stopped.log");
    if (r == 0) {
      GTEST_SKIP() << "the study finished before the signal: " << log;
    }
    ASSERT_EQ(r, code) << log;
    EXPECT_NE(log.find("PARTIAL"), std::string::npos) << log;
    // The store is consistent and says how the run ended.
    EXPECT_EQ(query(out / "study.sqlite", "PRAGMA integrity_check")[0][0], "ok");
    EXPECT_EQ(query(out / "study.sqlite", "SELECT value FROM meta WHERE key = 'status'")[0][0],
              std::string("interrupted by ") + name);
    // Partial outputs, and they say so.
    const json res = json::parse(slurp(out / "result.json"));
    EXPECT_EQ(res["partial"], true);
    EXPECT_EQ(res["interrupted_by"], name);
    std::size_t interrupted = 0;
    for (const auto& s : res["starts"]) interrupted += s.value("interrupted", false) ? 1 : 0;
    EXPECT_GE(interrupted, 1u);
    const std::string html = slurp(out / "report.html");
    EXPECT_NE(html.find("PARTIAL RESULTS"), std::string::npos);
    EXPECT_NE(html.find("(partial)</title>"), std::string::npos);
    for (const auto& e : fs::directory_iterator(out))
      EXPECT_EQ(e.path().string().find(".tmp"), std::string::npos) << e.path();
    // Every finished start's evaluations are all in the store.
    for (const auto& s : res["starts"]) {
      if (s.value("interrupted", false)) continue;
      const auto n = query(out / "study.sqlite", "SELECT COUNT(*) FROM evaluations WHERE task = '" +
                                                     s["task"].get<std::string>() + "'");
      EXPECT_EQ(std::stoul(n[0][0]), s["evaluations"].get<std::size_t>()) << s.dump();
    }
    // The resume finishes the study as if it had never stopped.
    const Result again = spmopt("run " + config.string() + " --resume --out " + out.string());
    ASSERT_EQ(again.rc, 0) << again.err;
    EXPECT_NE(again.out.find("finished starts skipped"), std::string::npos) << again.out;
    expect_same_outputs(d / "full", out, {{"history.csv"}, {"result.json"}});
    EXPECT_EQ(query(out / "study.sqlite", "SELECT value FROM meta WHERE key = 'status'")[0][0],
              "complete");
    EXPECT_EQ(query(out / "study.sqlite", "SELECT COUNT(*) FROM runs")[0][0], "2");
  }
  fs::remove_all(d);
}

TEST(Store, AStoppedGradientSolverResumesFromItsKeptStepsWithTheSameOutcome) {
  // Ipopt starts one after another, each a few seconds: a SIGINT lands inside one; its steps
  // (values and derivatives) are kept, and the resume replays them instead of computing them.
  const fs::path d = temp_dir();
  json cfg = json::parse(slurp(kConfigs + "/optimize_ipopt.json"));
  cfg["study"]["algorithm"]["starts"] = 3;
  std::ofstream(d / "ipopt.json") << cfg.dump(1);
  const fs::path config = d / "ipopt.json";
  int rc = 0;
  const double t_full = run_seconds(
      {"run", config.string(), "--quiet", "--out", (d / "full").string()}, d / "full.log", &rc);
  ASSERT_EQ(rc, 0) << slurp(d / "full.log");
  const fs::path out = d / "stopped";
  SpmoptProcess p({"run", config.string(), "--quiet", "--out", out.string()}, d / "stopped.log");
  wait_for_a_finished_task(out / "study.sqlite");
  std::this_thread::sleep_for(std::chrono::duration<double>(0.25 * t_full / 3));
  p.signal(SIGINT);
  const int r = p.wait();
  if (r == 0) GTEST_SKIP() << "the study finished before the signal";
  ASSERT_EQ(r, 130) << slurp(d / "stopped.log");
  const fs::path db = out / "study.sqlite";
  const std::size_t kept = std::stoul(query(db, "SELECT COUNT(*) FROM replay")[0][0]);
  EXPECT_GT(kept, 0u) << "the interrupted start's steps are kept";
  const Result again = spmopt("run " + config.string() + " --resume --out " + out.string());
  ASSERT_EQ(again.rc, 0) << again.err;
  const json res = json::parse(slurp(out / "result.json"));
  EXPECT_GT(res["store"]["solver_steps_replayed"].get<std::size_t>(), 0u) << again.out;
  EXPECT_EQ(query(db, "SELECT COUNT(*) FROM replay")[0][0], "0");  // gone once finished
  expect_same_outputs(d / "full", out, {{"history.csv"}, {"result.json"}});
  keep_on_failure(d);
}

TEST(Store, AFolderHoldingAStudyIsRefusedWithoutResumeOrForce) {
  const fs::path d = temp_dir();
  const std::string cfg = kConfigs + "/paper_baseline.json";
  const std::string out = (d / "o").string();
  ASSERT_EQ(spmopt("run " + cfg + " --quiet --out " + out).rc, 0);
  const std::string before = slurp(d / "o" / "summary.json");
  // Another study into the same folder: refused, nothing touched.
  const Result r = spmopt("run " + kConfigs + "/optimize_ipopt.json --quiet --out " + out);
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("already holds a study (study.sqlite); use --resume"), std::string::npos)
      << r.err;
  EXPECT_EQ(slurp(d / "o" / "summary.json"), before);
  EXPECT_FALSE(fs::exists(d / "o" / "result.json"));
  // --resume and --force together: a command-line error.
  EXPECT_EQ(spmopt("run " + cfg + " --resume --force --out " + out).rc, 2);
  // A folder with a study's files but no store (an older version): --resume is refused too.
  fs::create_directories(d / "old");
  std::ofstream(d / "old" / "report.html") << "old";
  const Result old = spmopt("run " + cfg + " --quiet --resume --out " + (d / "old").string());
  EXPECT_EQ(old.rc, 2);
  EXPECT_NE(old.err.find("no study.sqlite to resume from"), std::string::npos) << old.err;
  // --force replaces the study: a fresh store with one run.
  const Result f = spmopt("run " + kConfigs + "/optimize_ipopt.json --quiet --force --out " + out);
  ASSERT_EQ(f.rc, 0) << f.err;
  EXPECT_FALSE(fs::exists(d / "o" / "summary.json"));  // the evaluate study's file is gone
  EXPECT_TRUE(fs::exists(d / "o" / "result.json"));
  EXPECT_EQ(query(d / "o" / "study.sqlite", "SELECT COUNT(*) FROM runs")[0][0], "1");
  // --resume of a finished study recomputes nothing and writes the same outputs.
  const std::string result = slurp(d / "o" / "history.csv");
  const Result again = spmopt("run " + kConfigs + "/optimize_ipopt.json --resume --out " + out);
  ASSERT_EQ(again.rc, 0) << again.err;
  EXPECT_NE(again.out.find("4 finished starts skipped"), std::string::npos) << again.out;
  EXPECT_EQ(slurp(d / "o" / "history.csv"), result);
  fs::remove_all(d);
}

TEST(Store, ResumeAgainstAChangedConfigIsRefusedWithWhatChanged) {
  const fs::path d = temp_dir();
  const fs::path config = optimize_config(d);
  const std::string out = (d / "o").string();
  ASSERT_EQ(spmopt("run " + config.string() + " --quiet --out " + out).rc, 0);
  json cfg = json::parse(slurp(config));
  // The thread count changes no result: a resume with another one is accepted.
  cfg["study"]["threads"] = 1;
  std::ofstream(config) << cfg.dump(1);
  EXPECT_EQ(spmopt("run " + config.string() + " --quiet --resume --out " + out).rc, 0);
  cfg["study"]["algorithm"]["max_evals"] = 501;
  cfg["design"]["beta_deg"] = 44;
  std::ofstream(config) << cfg.dump(1);
  const std::string before = slurp(d / "o" / "result.json");
  const Result r = spmopt("run " + config.string() + " --quiet --resume --out " + out);
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("cannot resume: the config differs"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("/study/algorithm/max_evals: 500 -> 501"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("/design/beta_deg: 45"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(d / "o" / "result.json"), before);
  fs::remove_all(d);
}

TEST(Store, SchemaHoldsEveryEvaluationAsDocumented) {
  const fs::path d = temp_dir();
  const fs::path config = optimize_config(d);
  ASSERT_EQ(spmopt("run " + config.string() + " --quiet --out " + (d / "o").string()).rc, 0);
  const fs::path db = d / "o" / "study.sqlite";
  const json res = json::parse(slurp(d / "o" / "result.json"));
  // One row per evaluation, as many as history.csv and result.json count.
  EXPECT_EQ(std::stoul(query(db, "SELECT COUNT(*) FROM evaluations")[0][0]),
            res["evaluations"].get<std::size_t>());
  EXPECT_EQ(query(db, "SELECT COUNT(*) FROM tasks")[0][0], "10");
  // The documented columns, with units in the design keys' names.
  for (const char* col :
       {"task", "seq", "x", "alpha1_deg", "follows_trajectory", "feasible", "failure",
        "infeasible_reason", "fault", "objective", "rms_torque_Nm", "peak_torque_Nm", "seconds"})
    EXPECT_FALSE(query(db, std::string("SELECT ") + col + " FROM evaluations LIMIT 1").empty())
        << col;
  for (const auto& k : {"schema_version", "tool", "config_hash", "config", "status"})
    EXPECT_EQ(query(db, std::string("SELECT COUNT(*) FROM meta WHERE key = '") + k + "'")[0][0],
              "1")
        << k;
  // The best design's row: the same numbers as result.json, to the last digit.
  const std::size_t s = res["best"]["start"], k = res["best"]["evaluation"];
  const std::string where = " FROM evaluations WHERE task = 'start " + std::to_string(s) +
                            "' AND seq = " + std::to_string(k);
  EXPECT_EQ(query_double(db, "SELECT rms_torque_Nm" + where),
            res["best"]["metrics"]["rms_torque_Nm"].get<double>());
  EXPECT_EQ(query(db, "SELECT feasible" + where)[0][0], "1");
  // Infeasible rows carry their reason; the counts are the report's.
  std::size_t infeasible = 0;
  for (const auto& r : query(db,
                             "SELECT failure, COUNT(*) FROM evaluations WHERE failure != '' "
                             "GROUP BY failure")) {
    EXPECT_EQ(res["faults"]["by_reason"][r[0]].get<std::size_t>(), std::stoul(r[1])) << r[0];
    infeasible += std::stoul(r[1]);
  }
  EXPECT_EQ(
      std::stoul(query(db, "SELECT COUNT(*) FROM evaluations WHERE follows_trajectory = 0")[0][0]),
      infeasible);
  EXPECT_EQ(query(db,
                  "SELECT COUNT(*) FROM evaluations WHERE follows_trajectory = 0 AND "
                  "infeasible_reason IS NULL")[0][0],
            "0");
  fs::remove_all(d);
}

TEST(Store, AFinishedTaskKeepsExactlyItsOwnEvaluationsAndReopensAsRecorded) {
  const fs::path d = temp_dir();
  const studies::StudyConfig cfg = studies::load_config(optimize_config(d).string());
  const std::vector<std::string> keys = {"alpha1_deg", "alpha2_deg", "beta_deg", "gamma_deg",
                                         "proximal_density_kg_per_m"};
  auto point = [](std::size_t k) {
    optim::PointEval p;
    p.x = {90.0 + static_cast<double>(k), 80, 40, 30, 1};
    p.design_feasible = k % 3 != 0;
    p.feasible = p.design_feasible;
    p.metrics.rms_torque_Nm = k % 2 ? std::nan("") : 0.1 * static_cast<double>(k);
    p.infeasibility = {Reason::NoIkRoot, 0.25 * static_cast<double>(k), 1};
    return p;
  };
  {
    studies::StudyStore store(d.string(), cfg, keys, false);
    // An earlier, interrupted run recorded 10 evaluations; the rerun that finishes asks 6.
    for (std::size_t k = 0; k < 10; ++k) store.record("start 0", k, point(k));
    optim::TaskRecord r;
    r.evaluations = 6;
    r.status = "XTOL_REACHED";
    r.success = true;
    r.f = std::nan("");
    store.finish("start 0", r);
    EXPECT_EQ(store.evaluations("start 0").size(), 6u);
    store.close_run("complete");
  }
  studies::StudyStore again(d.string(), cfg, keys, true);
  EXPECT_TRUE(again.resumed());
  EXPECT_EQ(again.stored_at_open(), 6u);
  const auto rec = again.finished("start 0");
  ASSERT_TRUE(rec.has_value());
  EXPECT_EQ(rec->evaluations, 6u);
  EXPECT_EQ(rec->status, "XTOL_REACHED");
  EXPECT_TRUE(std::isnan(rec->f));
  const auto rows = again.evaluations("start 0");
  ASSERT_EQ(rows.size(), 6u);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const optim::PointEval want = point(k);
    EXPECT_EQ(rows[k].x, want.x);
    EXPECT_EQ(rows[k].design_feasible, want.design_feasible);
    const double a = rows[k].metrics.rms_torque_Nm, b = want.metrics.rms_torque_Nm;
    EXPECT_TRUE(a == b || (std::isnan(a) && std::isnan(b)));  // NaN kept exactly
    EXPECT_EQ(rows[k].infeasibility.t, want.infeasibility.t);
  }
  optim::PointEval found;
  EXPECT_TRUE(again.find(point(5).x, found));
  EXPECT_FALSE(again.find(point(7).x, found));  // the surplus rows are gone
  EXPECT_FALSE(again.finished("start 1").has_value());
  fs::remove_all(d);
}

}  // namespace
}  // namespace spm::test
