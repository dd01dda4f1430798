// The study store and its guarantees: a study killed (SIGKILL) at random instants and resumed
// gives exactly the outputs of an uninterrupted run; SIGINT and SIGTERM stop cleanly with a
// consistent store and partial outputs; a folder holding a study is never mixed into; a resume
// against a changed config is refused with what changed; the store's tables are what
// docs/STORE.md says. Under hostile input: the folder's lock holds whatever happens to its lock
// file (deleted, replaced, a symbolic link), and a damaged store (bytes flipped anywhere, rows
// edited) is refused with what is damaged, never read into results.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <functional>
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
      static const std::set<std::string> skip = {"wall_time_s", "seconds", "store",
                                                 "peak_memory_MB"};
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
/// gradient-based ones (epigraph form, recomputed on resume), Ipopt's (one at a time), NSGA-II,
/// and the hybrid (its gap subproblems placed from the front so far: the same on resume).
fs::path pareto_config(const fs::path& d) {
  json cfg = json::parse(slurp(kConfigs + "/paper_pareto.json"));
  cfg["study"].erase("reference_front");  // a path relative to configs/, of another problem
  cfg["study"]["methods"] = json::array(
      {{{"name", "epsilon_constraint"},
        {"points", 9},
        {"algorithm", {{"name", "nlopt:LN_COBYLA"}, {"max_evals", 60}}}},
       {{"name", "nnc"},
        {"points", 7},
        {"algorithm", {{"name", "nlopt:LD_SLSQP"}, {"max_evals", 15}}}},
       {{"name", "nnc"}, {"points", 2}, {"algorithm", {{"name", "ipopt"}, {"max_evals", 8}}}},
       {{"name", "nsga2"}, {"population", 16}, {"generations", 12}, {"seed", 3}},
       {{"name", "hybrid"}, {"evaluations", 900}, {"population", 16}, {"generations", 11}}});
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

/// A small optimize study (under a second): COBYLA from 3 starts.
fs::path small_optimize_config(const fs::path& d) {
  json cfg = json::parse(slurp(kConfigs + "/optimize_rms_torque.json"));
  cfg["study"]["algorithm"]["starts"] = 3;
  cfg["study"]["algorithm"]["max_evals"] = 150;
  std::ofstream(d / "small.json") << cfg.dump(1);
  return d / "small.json";
}

/// The free design keys of an optimize study's config (the store's columns).
std::vector<std::string> variable_keys(const studies::StudyConfig& cfg) {
  std::vector<std::string> keys;
  for (const auto& v : cfg.optimize->variables) keys.push_back(v.key);
  return keys;
}

/// The message of the StoreRefused that `f` throws, or "" when it throws none.
std::string refusal_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const studies::StoreRefused& e) {
    return e.what();
  }
  return "";
}

TEST(Store, AFolderLockHoldsWhateverHappensToItsLockFile) {
  const fs::path d = temp_dir();
  const std::string dir = d.string();
  auto second = [&] { return refusal_of([&] { studies::FolderLock b(dir); }); };
  {
    studies::FolderLock a(dir);
    EXPECT_TRUE(studies::FolderLock::held(dir));
    EXPECT_NE(second().find("another spmopt is running a study in"), std::string::npos);
    // Deleted, or replaced by another file: the folder itself stays locked.
    ASSERT_TRUE(fs::remove(d / ".spmopt.lock"));
    EXPECT_NE(second().find("another spmopt is running a study in"), std::string::npos);
    std::ofstream(d / ".spmopt.lock") << "";
    EXPECT_NE(second().find("another spmopt is running a study in"), std::string::npos);
    // --force deletes a study's files under the lock.
    std::ofstream(d / "study.sqlite") << "x";
    studies::check_output_folder(dir, studies::OutputMode::Force);
    EXPECT_FALSE(fs::exists(d / "study.sqlite"));
  }
  EXPECT_FALSE(studies::FolderLock::held(dir));
  // Never without it: nothing a live run may hold is deleted.
  std::ofstream(d / "study.sqlite") << "x";
  EXPECT_THROW(studies::check_output_folder(dir, studies::OutputMode::Force), std::logic_error);
  EXPECT_TRUE(fs::exists(d / "study.sqlite"));
  EXPECT_EQ(second(), "");  // free again once a is gone
  // A lock file that is not a regular file (a FIFO) is refused, never used as a lock.
  ASSERT_TRUE(fs::remove(d / ".spmopt.lock"));
  ASSERT_EQ(::mkfifo((d / ".spmopt.lock").c_str(), 0644), 0);
  EXPECT_NE(second().find(".spmopt.lock is not a regular file"), std::string::npos) << second();
  fs::remove_all(d);
}

TEST(Store, ADeletedLockFileLetsNoSecondRunReplaceALiveStudy) {
  const fs::path d = temp_dir();
  const fs::path config = small_optimize_config(d);
  const fs::path out = d / "o";
  ASSERT_EQ(spmopt("run " + config.string() + " --quiet --out " + out.string()).rc, 0);
  const std::string result = slurp(out / "result.json"), history = slurp(out / "history.csv");
  const studies::StudyConfig cfg = studies::load_config(config.string());
  {
    // Run A, in this process: the folder's lock and its live store (resumed).
    studies::FolderLock lock(out.string());
    studies::StudyStore live(out.string(), cfg, variable_keys(cfg), true);
    ASSERT_TRUE(fs::remove(out / ".spmopt.lock"));
    // Run B, with --force (it would delete A's store), --resume or neither: refused.
    for (const char* mode : {"--force", "--resume", ""}) {
      const Result b =
          spmopt("run " + config.string() + " --quiet " + mode + " --out " + out.string());
      EXPECT_EQ(b.rc, 2) << mode << ": " << b.err;
      EXPECT_NE(b.err.find("another spmopt is running a study in"), std::string::npos)
          << mode << ": " << b.err;
    }
    EXPECT_EQ(slurp(out / "result.json"), result);
    EXPECT_EQ(slurp(out / "history.csv"), history);
    live.close_run("complete");  // A's store is intact and still A's
  }
  const fs::path db = out / "study.sqlite";
  EXPECT_EQ(query(db, "PRAGMA integrity_check")[0][0], "ok");
  EXPECT_EQ(query(db, "SELECT COUNT(*) FROM runs")[0][0], "2");
  // With A gone, B's --force replaces the study.
  const Result b = spmopt("run " + config.string() + " --quiet --force --out " + out.string());
  ASSERT_EQ(b.rc, 0) << b.err;
  EXPECT_EQ(query(db, "SELECT COUNT(*) FROM runs")[0][0], "1");
  fs::remove_all(d);
}

TEST(Store, ALockFileThatIsASymbolicLinkIsNotFollowed) {
  const fs::path d = temp_dir();
  const fs::path out = d / "o";
  fs::create_directories(out);
  // A link to a file that does not exist (opening it to create would make it) or that does.
  fs::create_symlink(d / "victim", out / ".spmopt.lock");
  const std::string cmd = "run " + kConfigs + "/paper_baseline.json --quiet --out " + out.string();
  const Result r = spmopt(cmd);
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find(".spmopt.lock is a symbolic link, which spmopt does not follow"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(d / "victim"));
  EXPECT_FALSE(fs::exists(out / "study.sqlite"));
  std::ofstream(d / "victim") << "precious";
  EXPECT_EQ(spmopt(cmd).rc, 2);
  EXPECT_EQ(slurp(d / "victim"), "precious");
  EXPECT_TRUE(fs::is_symlink(out / ".spmopt.lock"));
  // Once the link is gone, the study runs.
  fs::remove(out / ".spmopt.lock");
  EXPECT_EQ(spmopt(cmd).rc, 0);
  fs::remove_all(d);
}

/// Runs `sql` on the store file (as a person's sqlite3 would, without the checksums).
void tamper(const fs::path& db, const std::string& sql) {
  sqlite3* h = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
  char* err = nullptr;
  EXPECT_EQ(sqlite3_exec(h, sql.c_str(), nullptr, nullptr, &err), SQLITE_OK)
      << sql << ": " << (err ? err : "");
  sqlite3_free(err);
  sqlite3_close(h);
}

TEST(Store, EveryStoredRowIsCheckedAgainstItsChecksumAndADamagedOneRefused) {
  const fs::path d = temp_dir();
  const studies::StudyConfig cfg = studies::load_config(optimize_config(d).string());
  const std::vector<std::string> keys = variable_keys(cfg);
  const fs::path made = d / "made";
  fs::create_directories(made);
  {
    studies::StudyStore store(made.string(), cfg, keys, false);
    for (std::size_t k = 0; k < 4; ++k) {
      optim::PointEval p;
      p.x = {90.0 + static_cast<double>(k), 80, -0.0, 30, 1};  // -0.0: stored as 0, still intact
      p.design_feasible = k != 2;
      p.feasible = p.design_feasible;
      p.infeasibility = {Reason::NoIkRoot, 0.5, 1};
      p.metrics.rms_torque_Nm = 0.25 * static_cast<double>(k);
      store.record("start 0", k, p);
      store.record("start 1", k, p);  // unfinished
    }
    optim::TaskRecord r;
    r.evaluations = 4;
    r.status = "XTOL_REACHED";
    store.finish("start 0", r);
    const double z[2] = {0.5, -1.5};
    store.keep("start 1", "values", z, 2, {1, 2, 3});
    store.close_run("interrupted by SIGINT");
  }
  {
    studies::StudyStore intact(made.string(), cfg, keys, true);  // every row reads back
    EXPECT_EQ(intact.stored_at_open(), 8u);
    EXPECT_EQ(intact.evaluations("start 0").size(), 4u);
    std::vector<double> v;
    EXPECT_TRUE(intact.replay("start 1", "values", std::vector<double>{0.5, -1.5}.data(), 2, v));
    EXPECT_EQ(intact.faults().by_reason.size(), 1u);
    intact.close_run("interrupted by SIGINT");
  }
  const std::pair<const char*, const char*> cases[] = {
      {"UPDATE evaluations SET model = zeroblob(length(model)) WHERE task = 'start 0' AND seq = 2",
       "table evaluations, row of task \"start 0\", seq 2: its contents do not match its "
       "checksum"},
      {"UPDATE evaluations SET alpha2_deg = 81 WHERE task = 'start 1' AND seq = 3",
       "table evaluations, row of task \"start 1\", seq 3"},
      {"UPDATE tasks SET record = replace(record, 'XTOL', 'FTOL')", "table tasks, row \"start 0\""},
      {"UPDATE meta SET value = replace(value, '500', '5000') WHERE key = 'config'",
       "table meta, row \"config\""},
      {"UPDATE replay SET data = zeroblob(length(data))", "table replay, row of task \"start 1\""},
      {"DELETE FROM evaluations WHERE task = 'start 0' AND seq = 3",
       "finished task \"start 0\" recorded 4 evaluations, 3 are stored"},
      {"ALTER TABLE evaluations RENAME COLUMN seconds TO secs",
       "its tables' definitions (sqlite_master) do not match their checksum"},
  };
  for (const auto& [sql, what] : cases) {
    SCOPED_TRACE(sql);
    const fs::path t = d / "tampered";
    fs::remove_all(t);
    fs::copy(made, t);
    tamper(t / "study.sqlite", sql);
    const std::string msg = refusal_of([&] { studies::StudyStore s(t.string(), cfg, keys, true); });
    EXPECT_NE(msg.find("study.sqlite is damaged: "), std::string::npos) << msg;
    EXPECT_NE(msg.find(what), std::string::npos) << msg;
    EXPECT_NE(msg.find("use --force to start the study again"), std::string::npos) << msg;
  }
  // A store's own tables and indexes besides (a person's, for queries) are no damage.
  tamper(made / "study.sqlite", "CREATE INDEX by_torque ON evaluations(rms_torque_Nm)");
  EXPECT_EQ(refusal_of([&] { studies::StudyStore s(made.string(), cfg, keys, true); }), "");
  fs::remove_all(d);
}

/// Flips byte `at` of `file` (xor with the nonzero `mask`).
void flip_byte(const fs::path& file, std::size_t at, unsigned char mask) {
  std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
  f.seekg(static_cast<std::streamoff>(at));
  char c = 0;
  f.get(c);
  f.seekp(static_cast<std::streamoff>(at));
  f.put(static_cast<char>(c ^ static_cast<char>(mask)));
}

/// Resumes a copy of the finished study in `full` whose store `damage` damaged: spmopt either
/// refuses (exit 2, saying the store is damaged, the earlier outputs untouched) or gives exactly
/// the outputs of the undamaged study. Returns the refusal ("" when it ran).
std::string resume_damaged(const fs::path& config, const fs::path& full, const fs::path& out,
                           const std::function<void(const fs::path&)>& damage) {
  fs::remove_all(out);
  fs::copy(full, out);
  damage(out / "study.sqlite");
  const Result r = spmopt("run " + config.string() + " --quiet --resume --out " + out.string());
  if (r.rc != 0) {
    EXPECT_EQ(r.rc, 2) << r.err;
    EXPECT_NE(r.err.find("study.sqlite"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("damaged"), std::string::npos) << r.err;
    EXPECT_EQ(slurp(out / "result.json"), slurp(full / "result.json"));
    EXPECT_EQ(slurp(out / "history.csv"), slurp(full / "history.csv"));
    return r.err.empty() ? "(no message)" : r.err;
  }
  expect_same_outputs(full, out, {{"history.csv"}, {"result.json"}});
  return "";
}

TEST(Store, ByteFlipsInAStoreAreRefusedOrChangeNothing) {
  const fs::path d = temp_dir();
  const fs::path config = small_optimize_config(d);
  const fs::path full = d / "full";
  ASSERT_EQ(spmopt("run " + config.string() + " --quiet --out " + full.string()).rc, 0);
  const fs::path db = full / "study.sqlite";
  ASSERT_FALSE(fs::exists(full / "study.sqlite-wal") && fs::file_size(full / "study.sqlite-wal"));
  const std::string bytes = slurp(db);
  // Inside row contents SQLite never checks: a model blob (found once in the file), a task's
  // record, the config in meta. Each is refused, naming the table and the row.
  const auto rows = query(db, "SELECT task, seq, hex(model) FROM evaluations ORDER BY id");
  ASSERT_GT(rows.size(), 20u);
  auto unhex = [](const std::string& h) {
    std::string b;
    for (std::size_t i = 0; i + 1 < h.size(); i += 2)
      b.push_back(static_cast<char>(std::stoi(h.substr(i, 2), nullptr, 16)));
    return b;
  };
  int blobs = 0;
  for (std::size_t i = 0; i < rows.size() && blobs < 6; i += rows.size() / 8) {
    const std::string blob = unhex(rows[i][2]);
    const std::size_t at = bytes.find(blob);
    if (at == std::string::npos || bytes.find(blob, at + 1) != std::string::npos) continue;
    SCOPED_TRACE("model blob of " + rows[i][0] + " seq " + rows[i][1]);
    const std::size_t k = at + (i * 37) % blob.size();
    const std::string err = resume_damaged(config, full, d / "t", [&](const fs::path& f) {
      flip_byte(f, k, static_cast<unsigned char>(1u << (i % 8)));
    });
    EXPECT_NE(err.find("table evaluations, row of task \"" + rows[i][0] + "\", seq " + rows[i][1] +
                       ": its contents do not match its checksum"),
              std::string::npos)
        << err;
    ++blobs;
  }
  EXPECT_GE(blobs, 4);
  for (const auto& [sql, what] :
       {std::pair{"SELECT record FROM tasks WHERE name = 'start 1'",
                  "table tasks, row \"start 1\""},
        {"SELECT value FROM meta WHERE key = 'config'", "table meta, row \"config\""}}) {
    // A piece of it that the file holds once (a long text spans overflow pages).
    const std::string text = query(db, sql)[0][0];
    std::size_t at = std::string::npos;
    for (std::size_t from = 0; from + 24 <= text.size() && at == std::string::npos; from += 20) {
      const std::size_t found = bytes.find(text.substr(from, 24));
      if (found != std::string::npos &&
          bytes.find(text.substr(from, 24), found + 1) == std::string::npos)
        at = found + 12;
    }
    ASSERT_NE(at, std::string::npos) << sql;
    const std::string err =
        resume_damaged(config, full, d / "t", [&](const fs::path& f) { flip_byte(f, at, 0x01); });
    EXPECT_NE(err.find(what), std::string::npos) << err;
  }
  // Anywhere: one flipped byte (it may land where nothing is read: the outputs are then the
  // same), or 1 to 16, at random places (fixed seeds).
  int refused = 0, trials = 0;
  for (unsigned seed = 1; seed <= 24; ++seed, ++trials) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    std::mt19937 rng(seed);
    std::uniform_int_distribution<std::size_t> where(0, bytes.size() - 1);
    std::uniform_int_distribution<int> mask(1, 255);
    const int flips = seed <= 12 ? 1 : 1 + static_cast<int>(seed * 7 % 16);
    const std::string err = resume_damaged(config, full, d / "t", [&](const fs::path& f) {
      for (int k = 0; k < flips; ++k)
        flip_byte(f, where(rng), static_cast<unsigned char>(mask(rng)));
    });
    refused += err.empty() ? 0 : 1;
  }
  std::cerr << refused << " of " << trials << " randomly damaged stores refused, the others "
            << "gave the same outputs\n";
  keep_on_failure(d);
}

}  // namespace
}  // namespace spm::test
