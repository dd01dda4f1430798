// The tool under hostile conditions (issue 16): SIGTERM and SIGINT in every phase of a study
// (a long evaluation, a sweep's output phase, gnuplot running) stop it with 143 / 130, partial
// outputs marked, the store not complete, and --resume finishes it; a closed standard output
// loses the terminal lines, not the study; a plot that fails is a failure (exit 3), named in the
// report and the JSON output; paths with an apostrophe plot; a killed run's plot folder is
// cleaned by the next run. Also core's cancellation hook (EvalOptions::stop).
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/resource.h>
#include <sys/stat.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstring>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "cli_util.hpp"
#include "spm/evaluate.hpp"
#include "spm/simd.hpp"
#include "spm/studies/config.hpp"
#include "spm/trajectory.hpp"

namespace spm::test {
namespace {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;
const std::string kConfigs = SPM_CONFIGS_DIR;

/// Removes a test's folder, or keeps it (and says where) when the test failed.
void keep_on_failure(const fs::path& d) {
  if (::testing::Test::HasFailure())
    std::cerr << "kept for inspection: " << d << "\n";
  else
    fs::remove_all(d);
}

/// The store's status (meta), or "" without a store.
std::string store_status(const fs::path& db) {
  sqlite3* h = nullptr;
  std::string v;
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(h, "SELECT value FROM meta WHERE key = 'status'", -1, &st, nullptr) ==
            SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
      v = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
  }
  sqlite3_close(h);
  return v;
}

/// How many evaluations the store holds (0 without a store).
std::size_t stored_rows(const fs::path& db) {
  sqlite3* h = nullptr;
  std::size_t n = 0;
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_stmt* st = nullptr;
    if (sqlite3_prepare_v2(h, "SELECT COUNT(*) FROM evaluations", -1, &st, nullptr) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
      n = static_cast<std::size_t>(sqlite3_column_int64(st, 0));
    sqlite3_finalize(st);
  }
  sqlite3_close(h);
  return n;
}

/// Waits (at most `limit`) for `p` to exist.
bool wait_for(const fs::path& p, std::chrono::seconds limit = std::chrono::seconds(60)) {
  const auto t0 = Clock::now();
  while (!fs::exists(p)) {
    if (Clock::now() - t0 > limit) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return true;
}

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// The paper's evaluate study over t_end_s seconds (100 samples a second), without the
/// workspace.
fs::path evaluate_config(const fs::path& d, double t_end_s, const std::string& file = "eval.json") {
  json cfg = json::parse(slurp(kConfigs + "/paper_baseline.json"));
  cfg["trajectory"]["t_end_s"] = t_end_s;
  cfg.erase("workspace");
  std::ofstream(d / file) << cfg.dump(1);
  return d / file;
}

/// configs/atlas_alpha1_alpha2.json without its workspace (quick points), with `steps1` x
/// `steps2` points when given (its own 31 x 31 otherwise), as d/sweep.json.
fs::path quick_sweep_config(const fs::path& d, int steps1 = 0, int steps2 = 0) {
  json cfg = json::parse(slurp(kConfigs + "/atlas_alpha1_alpha2.json"));
  cfg.erase("workspace");
  if (steps1 > 0) cfg["study"]["vary"]["alpha1_deg"]["steps"] = steps1;
  if (steps2 > 0) cfg["study"]["vary"]["alpha2_deg"]["steps"] = steps2;
  std::ofstream(d / "sweep.json") << cfg.dump(1);
  return d / "sweep.json";
}

/// A fake gnuplot in d/bin: `body` after "#!/bin/sh".
fs::path fake_gnuplot(const fs::path& d, const std::string& body) {
  fs::create_directories(d / "bin");
  const fs::path p = d / "bin" / "gnuplot";
  std::ofstream(p) << "#!/bin/sh\n" << body << "\n";
  fs::permissions(p, fs::perms::owner_all);
  return d / "bin";
}

/// A gnuplot that says it started (its pid into $SPM_TEST_MARK) and then takes half a minute.
std::map<std::string, std::string> slow_gnuplot_env(const fs::path& d) {
  const fs::path bin = fake_gnuplot(d, "echo $$ > \"$SPM_TEST_MARK\"\nexec sleep 30");
  return {{"PATH", bin.string() + ":" + std::getenv("PATH")},
          {"SPM_TEST_MARK", (d / "gnuplot.started").string()}};
}

/// The spmopt-plot-* entries of `tmp`.
std::vector<fs::path> plot_folders(const fs::path& tmp) {
  std::vector<fs::path> v;
  for (const auto& e : fs::directory_iterator(tmp))
    if (e.path().filename().string().rfind("spmopt-plot-", 0) == 0) v.push_back(e.path());
  return v;
}

TEST(HostileSignals, CoreStopHookEndsAnEvaluationBetweenBlocksOnly) {
  const fs::path d = temp_dir();
  const studies::StudyConfig cfg =
      studies::load_config(evaluate_config(d, 200.0).string());  // 20001 samples
  fs::remove_all(d);
  const Model model(cfg.design);
  const auto traj = make_trajectory(cfg.trajectory);
  const std::vector<PoseSample> samples = sample(*traj, cfg.trajectory.grid);
  ASSERT_GT(samples.size(), 3 * kStopCheckSamples);
  Data data(model);
  TimeSeries plain, hooked, stopped;
  const Evaluation a = evaluate_trajectory(model, data, samples, cfg.eval, &plain);
  EvalOptions o = cfg.eval;
  std::atomic<int> flag{0};
  o.stop = &flag;
  const Evaluation b = evaluate_trajectory(model, data, samples, o, &hooked);
  // No stop requested: bit-identical.
  ASSERT_TRUE(a.feasible);
  EXPECT_FALSE(a.stopped);
  EXPECT_TRUE(b.feasible);
  EXPECT_FALSE(b.stopped);
  EXPECT_EQ(a.metrics.samples, b.metrics.samples);
  EXPECT_EQ(std::memcmp(&a.metrics.rms_torque_Nm, &b.metrics.rms_torque_Nm, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&a.metrics.energy_J, &b.metrics.energy_J, sizeof(double)), 0);
  EXPECT_EQ(plain.tau, hooked.tau);
  // A stop requested: the evaluation ends after the first block, neither feasible nor infeasible.
  flag = 15;
  const Evaluation c = evaluate_trajectory(model, data, samples, o, &stopped);
  EXPECT_TRUE(c.stopped);
  EXPECT_FALSE(c.feasible);
  EXPECT_EQ(c.infeasibility.reason, Reason::None);
  EXPECT_EQ(c.metrics.samples, kStopCheckSamples);
  EXPECT_EQ(stopped.t.size(), kStopCheckSamples);
}

TEST(HostileSignals, SigtermAndSigintStopALongEvaluateStudy) {
  // 1,000,001 samples: some forty seconds to run; stopped a second into it.
  const fs::path d = temp_dir();
  const fs::path config = evaluate_config(d, 10000.0);
  for (const auto& [sig, name] : {std::pair{SIGTERM, "SIGTERM"}, std::pair{SIGINT, "SIGINT"}}) {
    SCOPED_TRACE(name);
    const fs::path out = d / name;
    test::SpmoptProcess p({"run", config.string(), "--out", out.string()},
                          d / (std::string(name) + ".log"));
    ASSERT_TRUE(wait_for(out / "study.sqlite"));
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    const auto t0 = Clock::now();
    p.signal(sig);
    const int rc = p.wait();
    const double after = seconds_since(t0);
    const std::string log = slurp(d / (std::string(name) + ".log"));
    ASSERT_EQ(rc, 128 + sig) << log;
    EXPECT_LT(after, 10.0) << "it ran on after the signal";
    EXPECT_NE(log.find("PARTIAL"), std::string::npos) << log;
    EXPECT_EQ(store_status(out / "study.sqlite"), std::string("interrupted by ") + name);
    const json sum = json::parse(slurp(out / "summary.json"));
    EXPECT_EQ(sum["partial"], true);
    EXPECT_EQ(sum["interrupted_by"], name);
    EXPECT_GE(sum["samples"].get<std::size_t>(), 1000000u);
    EXPECT_LT(sum["samples_evaluated"].get<std::size_t>(), sum["samples"].get<std::size_t>());
    const std::string html = slurp(out / "report.html");
    EXPECT_NE(html.find("PARTIAL RESULTS"), std::string::npos);
    EXPECT_NE(html.find("(partial)</title>"), std::string::npos);
    EXPECT_FALSE(fs::exists(out / "timeseries.csv"));
  }
  keep_on_failure(d);
}

TEST(HostileSignals, AStoppedEvaluateStudyResumesToTheUninterruptedOutputs) {
  const fs::path d = temp_dir();
  const fs::path config = evaluate_config(d, 100.0);  // 10001 samples: three blocks
  const Result full = spmopt("run " + config.string() + " --quiet --out " + (d / "full").string());
  ASSERT_EQ(full.rc, 0) << full.err;
  const fs::path out = d / "stopped";
  test::SpmoptProcess p({"run", config.string(), "--out", out.string()}, d / "stopped.log");
  ASSERT_TRUE(wait_for(out / "study.sqlite"));
  p.signal(SIGTERM);
  const int rc = p.wait();
  if (rc == 0) GTEST_SKIP() << "the study finished before the signal";
  ASSERT_EQ(rc, 143) << slurp(d / "stopped.log");
  EXPECT_EQ(store_status(out / "study.sqlite"), "interrupted by SIGTERM");
  EXPECT_EQ(json::parse(slurp(out / "summary.json"))["partial"], true);
  const Result again = spmopt("run " + config.string() + " --resume --out " + out.string());
  ASSERT_EQ(again.rc, 0) << again.err;
  EXPECT_EQ(store_status(out / "study.sqlite"), "complete");
  EXPECT_TRUE(slurp(out / "timeseries.csv") == slurp(d / "full" / "timeseries.csv"));
  json a = json::parse(slurp(out / "summary.json")),
       b = json::parse(slurp(d / "full" / "summary.json"));
  for (json* j : {&a, &b})
    for (const char* k : {"wall_time_s", "store", "faults", "peak_memory_MB"}) j->erase(k);
  EXPECT_EQ(a, b);
  EXPECT_FALSE(a.contains("partial"));
  keep_on_failure(d);
}

TEST(HostileSignals, SigtermInASweepsOutputPhaseStopsItAsPartialAndResumeFinishesIt) {
  const fs::path d = temp_dir();
  json cfg = json::parse(slurp(kConfigs + "/paper_baseline.json"));
  cfg["study"] = {{"kind", "sweep"},
                  {"name", "beta_line"},
                  {"vary", {{"beta_deg", {{"from", 30}, {"to", 60}, {"steps", 4}}}}}};
  cfg["trajectory"]["t_end_s"] = 1.0;
  cfg.erase("workspace");
  std::ofstream(d / "sweep.json") << cfg.dump(1);
  const fs::path config = d / "sweep.json", out = d / "out";
  {
    // The evaluations take a moment; the plots (a gnuplot that takes half a minute) longer.
    test::SpmoptProcess p({"run", config.string(), "--out", out.string()}, d / "stopped.log",
                          slow_gnuplot_env(d));
    ASSERT_TRUE(wait_for(d / "gnuplot.started"));
    const auto t0 = Clock::now();
    p.signal(SIGTERM);
    const int rc = p.wait();
    const std::string log = slurp(d / "stopped.log");
    ASSERT_EQ(rc, 143) << log;
    EXPECT_LT(seconds_since(t0), 10.0);
    EXPECT_NE(log.find("PARTIAL"), std::string::npos) << log;
  }
  EXPECT_EQ(store_status(out / "study.sqlite"), "interrupted by SIGTERM");
  const json sum = json::parse(slurp(out / "summary.json"));
  EXPECT_EQ(sum["partial"], true);
  EXPECT_EQ(sum["interrupted_by"], "SIGTERM");
  EXPECT_NE(sum["partial_reason"].get<std::string>().find("while its outputs were made"),
            std::string::npos);
  EXPECT_NE(slurp(out / "report.html").find("PARTIAL RESULTS"), std::string::npos);
  EXPECT_FALSE(fs::exists(out / "sweep.csv"));
  const Result again = spmopt("run " + config.string() + " --resume --quiet --out " + out.string());
  ASSERT_EQ(again.rc, 0) << again.err;
  EXPECT_EQ(store_status(out / "study.sqlite"), "complete");
  const Result full = spmopt("run " + config.string() + " --quiet --out " + (d / "full").string());
  ASSERT_EQ(full.rc, 0) << full.err;
  EXPECT_EQ(slurp(out / "sweep.csv"), slurp(d / "full" / "sweep.csv"));
  EXPECT_FALSE(json::parse(slurp(out / "summary.json")).contains("partial"));
  keep_on_failure(d);
}

TEST(HostileSignals, AStoreThatFailsMidSweepStopsItAndResumeFinishesIt) {
  // The sweep's store writer (its own thread) fails mid-sweep: a file size limit makes SQLite's
  // writes fail (EFBIG), as a full disk would. The sweep stops with the store's error and exit
  // code 1 and writes no output; what was committed stays; --resume without the limit finishes
  // it with the outputs of a run that never failed.
  const fs::path d = temp_dir();
  const fs::path config = quick_sweep_config(d), out = d / "out", ref = d / "ref";  // 961 points
  const std::string run = "run " + config.string() + " --quiet --out ";
  test::Result failed;
  {
    rlimit old{};
    ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old), 0);
    void (*old_handler)(int) = std::signal(SIGXFSZ, SIG_IGN);  // write() fails instead
    rlimit small = old;
    small.rlim_cur = 384 * 1024;  // the store passes it after a transaction or two
    ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
    failed = test::spmopt(run + out.string());
    ::setrlimit(RLIMIT_FSIZE, &old);
    std::signal(SIGXFSZ, old_handler);
  }
  EXPECT_EQ(failed.rc, 1) << failed.err;
  EXPECT_NE(failed.err.find("the study store failed, the study stopped: " +
                            (out / "study.sqlite").string()),
            std::string::npos)
      << failed.err;
  for (const char* f : {"sweep.csv", "summary.json", "report.html"})
    EXPECT_FALSE(fs::exists(out / f)) << f;
  const std::size_t kept = stored_rows(out / "study.sqlite");
  EXPECT_GT(kept, 0u);
  EXPECT_LT(kept, 961u);
  const test::Result resumed = test::spmopt(run + out.string() + " --resume");
  ASSERT_EQ(resumed.rc, 0) << resumed.err;
  EXPECT_EQ(store_status(out / "study.sqlite"), "complete");
  EXPECT_EQ(stored_rows(out / "study.sqlite"), 961u);
  ASSERT_EQ(test::spmopt(run + ref.string()).rc, 0);
  EXPECT_TRUE(slurp(out / "sweep.csv") == slurp(ref / "sweep.csv"));
  keep_on_failure(d);
}

TEST(HostileSignals, AResumeWithAnotherVectorizedKernelSaysTheStoreMixesThem) {
  // The kernels agree with the scalar path to 1e-12 relative, not to the bit: a store written by
  // runs of two kernels (a resume on another kind of processor; here SPM_SIMD) says so in
  // summary.json (store.simd_isas, store.simd_warning), the report and the log.
  if (resolve_simd_isa(SimdIsa::Sse2) == SimdIsa::Scalar) GTEST_SKIP() << "no SSE2 kernel";
  const fs::path d = temp_dir();
  const fs::path config = quick_sweep_config(d, 8, 8), out = d / "out";
  // spmopt run with SPM_SIMD=isa and `flag` (--force, --resume or none): its exit code.
  auto run = [&](const std::string& isa, const std::string& flag, const std::string& log) {
    std::vector<std::string> args{"run", config.string(), "--quiet", "--out", out.string()};
    if (!flag.empty()) args.push_back(flag);
    test::SpmoptProcess p(args, d / log, {{"SPM_SIMD", isa}});
    return p.wait();
  };
  auto store = [&] { return json::parse(slurp(out / "summary.json"))["store"]; };
  // One kernel: no warning.
  ASSERT_EQ(run("scalar", "", "a.log"), 0) << slurp(d / "a.log");
  json st = store();
  EXPECT_EQ(st["simd_isas"], json::array({"scalar"}));
  EXPECT_TRUE(st["simd_warning"].is_null());
  // --force starts again: one kernel again. A --resume with another kernel: both, and the
  // warning everywhere.
  ASSERT_EQ(run("sse2", "--force", "b.log"), 0) << slurp(d / "b.log");
  EXPECT_EQ(store()["simd_isas"], json::array({"sse2"}));
  ASSERT_EQ(run("scalar", "--resume", "c.log"), 0) << slurp(d / "c.log");
  st = store();
  EXPECT_EQ(st["simd_isas"], json::array({"sse2", "scalar"}));
  ASSERT_TRUE(st["simd_warning"].is_string());
  const std::string w = st["simd_warning"].get<std::string>();
  EXPECT_NE(w.find("runs of more than one vectorized kernel (sse2, scalar:"), std::string::npos)
      << w;
  EXPECT_NE(slurp(d / "c.log").find("spmopt: warning: " + w), std::string::npos);
  EXPECT_NE(slurp(out / "report.html").find("more than one vectorized kernel"), std::string::npos);
  // The same kernel again: recorded once.
  ASSERT_EQ(run("sse2", "--resume", "e.log"), 0) << slurp(d / "e.log");
  EXPECT_EQ(store()["simd_isas"], json::array({"sse2", "scalar"}));
  keep_on_failure(d);
}

TEST(HostileSignals, ATerminalCtrlCReachesSpmoptNotGnuplot) {
  // A Ctrl-C goes to the terminal's foreground process group: spmopt (its own group here, as a
  // job of a shell) and, before the fix, the gnuplot it ran, which died silently.
  const fs::path d = temp_dir();
  const fs::path config = evaluate_config(d, 1.0), out = d / "out";
  test::SpmoptProcess p({"run", config.string(), "--out", out.string()}, d / "run.log",
                        slow_gnuplot_env(d), -1, true);
  ASSERT_TRUE(wait_for(d / "gnuplot.started"));
  ::kill(-p.pid(), SIGINT);
  const int rc = p.wait();
  ASSERT_EQ(rc, 130) << slurp(d / "run.log");
  EXPECT_EQ(store_status(out / "study.sqlite"), "interrupted by SIGINT");
  EXPECT_EQ(json::parse(slurp(out / "summary.json"))["partial"], true);
  keep_on_failure(d);
}

TEST(HostileSignals, AClosedStdoutLosesTheTerminalLinesNotTheStudy) {
  // `spmopt run ... | head -1`: the reader has gone when spmopt writes.
  const fs::path d = temp_dir();
  const fs::path config = evaluate_config(d, 2.0), out = d / "out";
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  ::close(fds[0]);
  test::SpmoptProcess p({"run", config.string(), "--out", out.string()}, d / "err.log", {}, fds[1]);
  ::close(fds[1]);
  const int rc = p.wait();
  const std::string err = slurp(d / "err.log");
  ASSERT_EQ(rc, 0) << err;
  EXPECT_EQ(store_status(out / "study.sqlite"), "complete");
  EXPECT_TRUE(fs::exists(out / "timeseries.csv"));
  EXPECT_FALSE(json::parse(slurp(out / "summary.json")).contains("partial"));
  EXPECT_NE(err.find("terminal output could not be written"), std::string::npos) << err;
  keep_on_failure(d);
}

TEST(HostileSignals, AFailingPlotIsAReportedFailureWithExitCode3) {
  const fs::path d = temp_dir();
  const fs::path config = evaluate_config(d, 2.0);
  // A gnuplot that fails.
  const fs::path bin = fake_gnuplot(d, "echo 'fake gnuplot: broken' >&2\nexit 1");
  test::SpmoptProcess p({"run", config.string(), "--quiet", "--out", (d / "a").string()},
                        d / "a.log", {{"PATH", bin.string() + ":" + std::getenv("PATH")}});
  ASSERT_EQ(p.wait(), 3) << slurp(d / "a.log");
  // TMPDIR not a folder: no plot can be drawn.
  test::SpmoptProcess q({"run", config.string(), "--quiet", "--out", (d / "b").string()},
                        d / "b.log", {{"TMPDIR", (d / "no such folder").string()}});
  ASSERT_EQ(q.wait(), 3) << slurp(d / "b.log");
  for (const auto& [dir, why] :
       {std::pair{"a", "gnuplot exited with status 1: fake gnuplot: broken"},
        std::pair{"b", "no usable temporary folder"}}) {
    SCOPED_TRACE(dir);
    const std::string html = slurp(d / dir / "report.html");
    EXPECT_NE(html.find("Plot failed"), std::string::npos);
    EXPECT_NE(html.find(why), std::string::npos);
    EXPECT_EQ(html.find("nothing finite"), std::string::npos);
    const json sum = json::parse(slurp(d / dir / "summary.json"));
    ASSERT_TRUE(sum.contains("plot_failures"));
    ASSERT_GE(sum["plot_failures"].size(), 6u);
    EXPECT_NE(sum["plot_failures"][0].get<std::string>().find(why), std::string::npos)
        << sum["plot_failures"];
    EXPECT_EQ(store_status(d / dir / "study.sqlite").rfind("outputs incomplete", 0), 0u);
    EXPECT_NE(slurp(d / (std::string(dir) + ".log")).find("plot(s) failed"), std::string::npos);
    EXPECT_TRUE(fs::exists(d / dir / "timeseries.csv"));
  }
  keep_on_failure(d);
}

TEST(HostileSignals, PathsWithAnApostropheGetTheirPlots) {
  const fs::path d = temp_dir();
  const fs::path config = evaluate_config(d, 2.0);
  const fs::path tmp = d / "it's tmp", out = d / "Bob's out";
  fs::create_directories(tmp);
  test::SpmoptProcess p({"run", config.string(), "--quiet", "--out", out.string()}, d / "run.log",
                        {{"TMPDIR", tmp.string()}});
  ASSERT_EQ(p.wait(), 0) << slurp(d / "run.log");
  const std::string html = slurp(out / "report.html");
  EXPECT_NE(html.find("<svg"), std::string::npos);
  EXPECT_EQ(html.find("Plot omitted"), std::string::npos);
  EXPECT_EQ(html.find("Plot failed"), std::string::npos);
  EXPECT_TRUE(plot_folders(tmp).empty());  // removed at the end
  keep_on_failure(d);
}

TEST(HostileSignals, APlotFolderLeftByAKilledRunIsRemovedByTheNextRun) {
  const fs::path d = temp_dir();
  const fs::path config = evaluate_config(d, 1.0), tmp = d / "tmp";
  fs::create_directories(tmp);
  {
    std::map<std::string, std::string> env = slow_gnuplot_env(d);
    env["TMPDIR"] = tmp.string();
    test::SpmoptProcess p({"run", config.string(), "--quiet", "--out", (d / "a").string()},
                          d / "a.log", env);
    ASSERT_TRUE(wait_for(d / "gnuplot.started"));
    p.signal(SIGKILL);
    EXPECT_EQ(p.wait(), -SIGKILL);
    std::string pid;
    for (int i = 0; i < 100 && pid.empty(); ++i) {
      pid = slurp(d / "gnuplot.started");
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    if (!pid.empty()) ::kill(std::stoi(pid), SIGKILL);  // the orphaned gnuplot
  }
  const std::vector<fs::path> left = plot_folders(tmp);
  ASSERT_EQ(left.size(), 1u);
  // An hour old, its process gone; and a recent one of another (maybe running) spmopt.
  fs::last_write_time(left[0], fs::file_time_type::clock::now() - std::chrono::hours(2));
  fs::create_directories(tmp / "spmopt-plot-1-recent");
  test::SpmoptProcess q({"run", config.string(), "--quiet", "--out", (d / "b").string()},
                        d / "b.log", {{"TMPDIR", tmp.string()}});
  ASSERT_EQ(q.wait(), 0) << slurp(d / "b.log");
  const std::vector<fs::path> now = plot_folders(tmp);
  ASSERT_EQ(now.size(), 1u);
  EXPECT_EQ(now[0].filename(), "spmopt-plot-1-recent");
  keep_on_failure(d);
}

TEST(HostileSignals, ASweepOfSeveralChunksStoppedMidwayResumesReusingEveryStoredPoint) {
  // 13500 points, more than three chunks of kSweepChunk: the resume reads each chunk's stored
  // points back (stored_range), a chunk the stop cut short among them.
  const fs::path d = temp_dir();
  const fs::path config = quick_sweep_config(d, 150, 90), out = d / "out";
  std::size_t stored = 0;
  {
    test::SpmoptProcess p({"run", config.string(), "--out", out.string(), "--threads", "1"},
                          d / "stopped.log");
    const auto t0 = Clock::now();
    while (stored_rows(out / "study.sqlite") < 5000 && seconds_since(t0) < 120)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    p.signal(SIGTERM);
    const int rc = p.wait();
    if (rc == 0) GTEST_SKIP() << "the sweep finished before the signal";
    ASSERT_EQ(rc, 143) << slurp(d / "stopped.log");
    stored = stored_rows(out / "study.sqlite");
  }
  ASSERT_GE(stored, 5000u);
  ASSERT_LT(stored, 13500u);
  const Result again =
      spmopt("run " + config.string() + " --resume --quiet --threads 2 --out " + out.string());
  ASSERT_EQ(again.rc, 0) << again.err;
  const json sum = json::parse(slurp(out / "summary.json"));
  EXPECT_EQ(sum["store"]["evaluations_reused"].get<std::size_t>(), stored);
  EXPECT_EQ(stored_rows(out / "study.sqlite"), 13500u);
  const Result full = spmopt("run " + config.string() + " --quiet --out " + (d / "full").string());
  ASSERT_EQ(full.rc, 0) << full.err;
  EXPECT_TRUE(slurp(out / "sweep.csv") == slurp(d / "full" / "sweep.csv"));
  keep_on_failure(d);
}

}  // namespace
}  // namespace spm::test
