// Constant memory in the size of the work (issue 16): the bounded summaries the reports draw
// from (SeriesSummary, SweepSummary) against the full data, and the peak memory of spmopt itself
// on evaluate and sweep studies of growing size, and the disk-space check that replaced the sweep
// cap.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>

#include "cli_util.hpp"
#include "spm/metric_table.hpp"
#include "spm/paper.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/series_summary.hpp"
#include "spm/studies/sweep_study.hpp"

namespace spm::studies {
namespace {

using json = nlohmann::json;
using test::slurp;
using test::temp_dir;
namespace fs = std::filesystem;

/// One column of a TimeSeries: component i of a vector field, or a scalar field (i = -1).
struct Column {
  const char* name;
  double (*get)(const TimeSeries&, std::size_t);
};
const Column kColumns[] = {
    {"tau1", [](const TimeSeries& s, std::size_t k) { return s.tau[k][0]; }},
    {"thetadot3", [](const TimeSeries& s, std::size_t k) { return s.thetadot[k][2]; }},
    {"thetaddot2", [](const TimeSeries& s, std::size_t k) { return s.thetaddot[k][1]; }},
    {"tau_grav2", [](const TimeSeries& s, std::size_t k) { return s.tau_grav[k][1]; }},
    {"tau_acc1", [](const TimeSeries& s, std::size_t k) { return s.tau_acc[k][0]; }},
    {"x2", [](const TimeSeries& s, std::size_t k) { return s.x[k][1]; }},
    {"serial3", [](const TimeSeries& s, std::size_t k) { return s.serial[k][2]; }},
    {"cond", [](const TimeSeries& s, std::size_t k) { return s.cond[k]; }},
    {"parallel", [](const TimeSeries& s, std::size_t k) { return s.parallel[k]; }},
    {"clearance", [](const TimeSeries& s, std::size_t k) { return s.link_clearance_deg[k]; }},
};

/// n samples of random values (the split undefined on every 5th and on [n/3, n/2)), given to
/// both sinks.
void feed(std::size_t n, SampleSink& a, SampleSink& b) {
  const Model model(paper_design());
  Data d(model);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  auto v3 = [&] { return Eigen::Vector3d(g(rng), g(rng), g(rng)); };
  PoseSample s;
  for (std::size_t k = 0; k < n; ++k) {
    s.t = 0.001 * static_cast<double>(k);
    s.x = v3();
    d.theta = v3();
    d.thetadot = v3();
    d.thetaddot = v3();
    d.tau = v3();
    d.tau_acc = v3();
    d.tau_vel = v3();
    d.tau_grav = v3();
    d.serial_measure = v3();
    d.cond = 1 + std::abs(g(rng));
    d.parallel_measure = std::abs(g(rng));
    const double clearance = 10 + g(rng);
    const bool split = k % 5 != 0 && !(k >= n / 3 && k < n / 2);
    a.add(s, d, split, clearance);
    b.add(s, d, split, clearance);
  }
}

TEST(SeriesSummary, KeepsEverySampleOfAShortTrajectory) {
  const std::size_t n = SeriesSummary::kFullSamples;
  SeriesSummary sum(n);
  TimeSeries full;
  TimeSeriesSink ref(full);
  feed(n, sum, ref);
  EXPECT_FALSE(sum.downsampled());
  const TimeSeries& s = sum.series();
  ASSERT_EQ(s.t.size(), n);
  for (std::size_t k = 0; k < n; ++k) {
    ASSERT_EQ(s.t[k], full.t[k]);
    ASSERT_EQ(s.split_defined[k], full.split_defined[k]);
    for (const Column& c : kColumns) {
      const double a = c.get(s, k), b = c.get(full, k);
      ASSERT_TRUE(a == b || (std::isnan(a) && std::isnan(b))) << c.name << " " << k;
    }
  }
}

TEST(SeriesSummary, ALongTrajectoryKeepsEachBucketsExtremesInOrderInBoundedRows) {
  // 3752 buckets of 16 samples, the last of 1 sample (one row).
  const std::size_t n = 3 * SeriesSummary::kFullSamples + 17;
  SeriesSummary sum(n);
  TimeSeries full;
  TimeSeriesSink ref(full);
  feed(n, sum, ref);
  ASSERT_TRUE(sum.downsampled());
  const std::size_t B = sum.bucket_samples();
  EXPECT_EQ(B, (n + SeriesSummary::kBuckets - 1) / SeriesSummary::kBuckets);
  const TimeSeries& s = sum.series();
  const std::size_t buckets = (n + B - 1) / B;
  ASSERT_EQ(s.t.size(), 2 * buckets - 1);  // the last bucket holds one sample
  EXPECT_LE(s.t.size(), 2 * SeriesSummary::kBuckets);
  for (std::size_t b = 0; b < buckets; ++b) {
    const std::size_t k0 = b * B, k1 = std::min(n, k0 + B);
    const std::size_t r0 = 2 * b, r1 = k1 - k0 > 1 ? r0 + 1 : r0;
    ASSERT_EQ(s.t[r0], full.t[k0]);
    ASSERT_EQ(s.t[r1], full.t[k1 - 1]);
    bool any_split = false;
    for (std::size_t k = k0; k < k1; ++k) any_split = any_split || full.split_defined[k];
    ASSERT_EQ(s.split_defined[r0] != 0, any_split) << b;
    for (const Column& c : kColumns) {
      // The extremes over the samples where the column is defined, independently.
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      std::size_t klo = 0, khi = 0;
      for (std::size_t k = k0; k < k1; ++k) {
        const double v = c.get(full, k);
        if (std::isnan(v)) continue;
        if (v < lo) lo = v, klo = k;
        if (v > hi) hi = v, khi = k;
      }
      const double a = c.get(s, r0), z = c.get(s, r1);
      if (lo > hi) {  // no defined value: a split column of a bucket without the split
        ASSERT_TRUE(std::isnan(a) && std::isnan(z)) << c.name << " bucket " << b;
        continue;
      }
      if (r0 == r1) {
        ASSERT_EQ(a, lo) << c.name;
        continue;
      }
      ASSERT_EQ(a, klo <= khi ? lo : hi) << c.name << " bucket " << b;
      ASSERT_EQ(z, klo <= khi ? hi : lo) << c.name << " bucket " << b;
    }
  }
}

/// The atlas config with two axes of `s0` and `s1` steps and no workspace.
StudyConfig sweep_config(int s0, int s1) {
  StudyConfig cfg = load_config(std::string(SPM_CONFIGS_DIR) + "/atlas_alpha1_alpha2.json");
  cfg.workspace.reset();
  cfg.sweep = {SweepAxis{"alpha1_deg", 60, 120, s0}, SweepAxis{"alpha2_deg", 60, 120, s1}};
  return cfg;
}

TEST(SweepSummary, CellsAreTheMeansOfTheirFeasiblePointsAndTheBestIsTheFirstOfEquals) {
  // 3 x kMaxCells2 steps: cells of 3 (kMaxCells2 cells); 3 steps: one cell each
  const int s0 = 3 * SweepSummary::kMaxCells2, s1 = 3;
  const StudyConfig cfg = sweep_config(s0, s1);
  SweepSummary sum(cfg);
  const auto& ms = sum.metrics();
  const auto it = std::find_if(ms.begin(), ms.end(),
                               [](const MetricDef* d) { return d->name == "peak_torque_Nm"; });
  ASSERT_NE(it, ms.end());
  const auto m = static_cast<std::size_t>(it - ms.begin());
  std::vector<SweepPoint> pts;
  for (int i = 0; i < s0; ++i)
    for (int j = 0; j < s1; ++j) {
      SweepPoint p;
      p.values = {cfg.sweep[0].value(i), cfg.sweep[1].value(j)};
      // Rows 30..35 (cells 10 and 11) all infeasible, and every 7th point.
      const std::size_t idx = pts.size();
      p.ev.feasible = !(i >= 30 && i < 36) && idx % 7 != 0;
      if (!p.ev.feasible) p.ev.infeasibility.reason = Reason::ParallelSingularity;
      // Ties: the least value, 0.5, at several points; the first is the best.
      p.ev.metrics.peak_torque_Nm = i % 50 == 13 ? 0.5 : 1 + 0.01 * i + 0.1 * j;
      p.ev.metrics.samples = 10;
      pts.push_back(p);
      sum.add(idx, p);
    }
  EXPECT_TRUE(sum.binned());
  EXPECT_EQ(sum.cells(0), SweepSummary::kMaxCells2);
  EXPECT_EQ(sum.cells(1), 3);
  EXPECT_EQ(sum.cell_steps(0), 3);
  EXPECT_EQ(sum.points(), pts.size());
  std::size_t feasible = 0;
  for (const auto& p : pts) feasible += p.ev.feasible;
  EXPECT_EQ(sum.feasible(), feasible);
  EXPECT_EQ(sum.reasons().at("parallel_singularity"), pts.size() - feasible);
  for (int ci = 0; ci < SweepSummary::kMaxCells2; ++ci)
    for (int cj = 0; cj < 3; ++cj) {
      const auto c = static_cast<std::size_t>(ci * 3 + cj);
      double sum_v = 0, sum_x = 0, sum_y = 0;
      int nf = 0;
      for (int i = 3 * ci; i < 3 * ci + 3; ++i) {
        const SweepPoint& p = pts[static_cast<std::size_t>(i * s1 + cj)];
        sum_x += p.values[0];
        sum_y += p.values[1];
        if (p.ev.feasible) sum_v += p.ev.metrics.peak_torque_Nm, ++nf;
      }
      EXPECT_DOUBLE_EQ(sum.cell_coord(c, 0), sum_x / 3);
      EXPECT_EQ(sum.cell_coord(c, 1), sum_y / 3);  // three equal values
      EXPECT_EQ(sum.cell_shown(c, m), nf > 0) << ci << " " << cj;
      if (nf > 0)  // the same sums in the same order: equal to the last bit
        EXPECT_EQ(sum.cell_value(c, m), sum_v / nf) << ci << " " << cj;
      else
        EXPECT_TRUE(std::isnan(sum.cell_value(c, m)));
    }
  EXPECT_FALSE(sum.cell_shown(10 * 3 + 1, m));  // the infeasible rows
  const SweepPoint* best = nullptr;
  for (const auto& p : pts)
    if (p.ev.feasible && (!best || p.ev.metrics.peak_torque_Nm < best->ev.metrics.peak_torque_Nm))
      best = &p;
  ASSERT_TRUE(sum.best(m).found);
  EXPECT_EQ(sum.best(m).value, 0.5);
  EXPECT_EQ(sum.best(m).at, best->values);
}

TEST(SweepSummary, UnevenCellsAreDrawnOnARegularGrid) {
  // 101 steps in cells of 2: 51 cells, the last of one step; a map's pixels stay evenly spaced.
  const int s0 = SweepSummary::kMaxCells2 + 1;
  const StudyConfig cfg = sweep_config(s0, 4);
  SweepSummary sum(cfg);
  ASSERT_EQ(sum.cell_steps(0), 2);
  ASSERT_EQ(sum.cells(0), 51);
  for (std::size_t idx = 0; idx < static_cast<std::size_t>(s0 * 4); ++idx) {
    SweepPoint p;
    p.values = {cfg.sweep[0].value(static_cast<int>(idx / 4)),
                cfg.sweep[1].value(static_cast<int>(idx % 4))};
    p.ev.feasible = true;
    sum.add(idx, p);
  }
  const double h = 60.0 / (s0 - 1);
  for (int ci = 0; ci < 51; ++ci) {
    const auto c = static_cast<std::size_t>(ci * 4 + 1);
    EXPECT_NEAR(sum.cell_center(c, 0), 60 + h * (2 * ci + 0.5), 1e-12) << ci;
    EXPECT_EQ(sum.cell_center(c, 1), cfg.sweep[1].value(1));  // not binned: the point's value
  }
  // The last cell's points: its one step, 120; its mean is that, its centre half a step on.
  EXPECT_EQ(sum.cell_coord(50 * 4, 0), 120.0);
  EXPECT_NEAR(sum.cell_center(50 * 4, 0), 120 + h / 2, 1e-12);
}

TEST(SweepSummary, AnUnbinnedGridKeepsEveryPointAsItsOwnCell) {
  const StudyConfig cfg = sweep_config(7, 5);
  SweepSummary sum(cfg);
  EXPECT_FALSE(sum.binned());
  ASSERT_EQ(sum.cell_count(), 35u);
  for (std::size_t idx = 0; idx < 35; ++idx) {
    SweepPoint p;
    p.values = {cfg.sweep[0].value(static_cast<int>(idx / 5)),
                cfg.sweep[1].value(static_cast<int>(idx % 5))};
    p.ev.feasible = true;
    p.ev.metrics.rms_torque_Nm = 0.1 * static_cast<double>(idx) + 1e-3;
    sum.add(idx, p);
  }
  const auto& ms = sum.metrics();
  const auto m = static_cast<std::size_t>(
      std::find_if(ms.begin(), ms.end(),
                   [](const MetricDef* d) { return d->name == "rms_torque_Nm"; }) -
      ms.begin());
  for (std::size_t idx = 0; idx < 35; ++idx) {
    EXPECT_EQ(sum.cell_value(idx, m), 0.1 * static_cast<double>(idx) + 1e-3);  // the point's own
    EXPECT_EQ(sum.cell_coord(idx, 0), cfg.sweep[0].value(static_cast<int>(idx / 5)));
  }
}

// --- spmopt's own peak memory -------------------------------------------------------------

/// Runs `spmopt run CONFIG --out OUT --quiet`: its exit code and its own peak resident memory,
/// MB, as summary.json records it (VmHWM: the process's own, unlike a wait4 ru_maxrss, which
/// holds the spawning test's high-water mark and the gnuplot children's).
std::pair<int, double> run_measured(const fs::path& config, const fs::path& out,
                                    const fs::path& log) {
  test::SpmoptProcess p(
      {"run", config.string(), "--out", out.string(), "--quiet", "--threads", "2"}, log);
  const int rc = p.wait();
  if (rc != 0) return {rc, 0.0};
  return {rc, json::parse(slurp(out / "summary.json")).at("peak_memory_MB").get<double>()};
}

#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define SPM_TEST_SANITIZED 1  // clang
#endif
#endif
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__) || defined(SPM_TEST_SANITIZED)
constexpr bool kSanitized = true;  // shadow memory and quarantine are the sanitizer's, not ours
#else
constexpr bool kSanitized = false;
#endif

// The tool's memory must not grow with the work. Before issue 16 an evaluate held about
// 1.35 kB per sample (the samples, the series, the CSV in memory) and a sweep about 2.6 kB per
// point; the bounds below are a small fraction of what those would add.
TEST(ConstantMemory, AnEvaluateOfTenTimesTheSamplesTakesTheSameMemory) {
  if (kSanitized) GTEST_SKIP() << "memory is the sanitizer's in this build";
  const fs::path d = temp_dir();
  json cfg = json::parse(slurp(std::string(SPM_CONFIGS_DIR) + "/paper_baseline.json"));
  cfg.erase("workspace");
  double peak[2] = {0, 0};
  const std::size_t samples[2] = {30000, 300000};
  for (int i = 0; i < 2; ++i) {
    cfg["trajectory"]["dt_s"] = 6.5 / static_cast<double>(samples[i] - 1);
    std::ofstream(d / "c.json") << cfg.dump(1);
    const fs::path out = d / ("o" + std::to_string(i));
    const auto [rc, mb] = run_measured(d / "c.json", out, d / "log");
    ASSERT_EQ(rc, 0) << slurp(d / "log");
    peak[i] = mb;
    // Every sample is in timeseries.csv (its header and a row each).
    const std::string csv = slurp(out / "timeseries.csv");
    EXPECT_EQ(static_cast<std::size_t>(std::count(csv.begin(), csv.end(), '\n')), samples[i] + 1);
  }
  std::cout << "peak memory of an evaluate: " << peak[0] << " MB at 30000 samples, " << peak[1]
            << " MB at 300000\n";
  // 270000 more samples would have taken 365 MB more; 16 MB covers allocator noise.
  EXPECT_LT(peak[1] - peak[0], 16.0);
  EXPECT_LT(peak[1], 150.0);
  const std::string report = slurp(d / "o1" / "report.html");
  EXPECT_NE(report.find("summary of the 300000 evaluated samples"), std::string::npos);
  fs::remove_all(d);
}

TEST(ConstantMemory, ASweepOfFourTimesThePointsTakesTheSameMemory) {
  if (kSanitized) GTEST_SKIP() << "memory is the sanitizer's in this build";
  const fs::path d = temp_dir();
  json cfg = json::parse(slurp(std::string(SPM_CONFIGS_DIR) + "/atlas_alpha1_alpha2.json"));
  cfg.erase("workspace");
  cfg["trajectory"]["t_end_s"] = 0.1;  // 11 samples: the points, not the trajectory, are the work
  double peak[2] = {0, 0};
  // 200 and 400 steps per axis: both atlases binned to 100 x 100 cells (cells of 2 x 2 and of
  // 4 x 4 designs), so the reports are alike and only the points differ.
  const int steps[2] = {200, 400};
  for (int i = 0; i < 2; ++i) {
    cfg["study"]["vary"]["alpha1_deg"]["steps"] = steps[i];
    cfg["study"]["vary"]["alpha2_deg"]["steps"] = steps[i];
    std::ofstream(d / "c.json") << cfg.dump(1);
    const fs::path out = d / ("o" + std::to_string(i));
    const auto [rc, mb] = run_measured(d / "c.json", out, d / "log");
    ASSERT_EQ(rc, 0) << slurp(d / "log");
    peak[i] = mb;
    const std::string csv = slurp(out / "sweep.csv");
    EXPECT_EQ(static_cast<std::size_t>(std::count(csv.begin(), csv.end(), '\n')),
              static_cast<std::size_t>(steps[i] * steps[i]) + 1);
  }
  std::cout << "peak memory of a sweep: " << peak[0] << " MB at 40000 points, " << peak[1]
            << " MB at 160000\n";
  // 120000 more points would have taken 310 MB more; 16 MB covers allocator noise.
  EXPECT_LT(peak[1] - peak[0], 16.0);
  EXPECT_LT(peak[1], 150.0);
  EXPECT_NE(slurp(d / "o1" / "report.html").find("Drawn binned: each cell is the mean over 4 x 4"),
            std::string::npos);
  fs::remove_all(d);
}

TEST(ConstantMemory, AStudyTheDiskCannotHoldIsRefusedUpFrontWithTheEstimate) {
  // 100000 x 100000 points, beyond the old cap of a million: refused for its size on disk
  // (about 14 TB), before anything is evaluated or stored.
  const fs::path d = temp_dir();
  json cfg = json::parse(slurp(std::string(SPM_CONFIGS_DIR) + "/atlas_alpha1_alpha2.json"));
  cfg["study"]["vary"]["alpha1_deg"]["steps"] = 100000;
  cfg["study"]["vary"]["alpha2_deg"]["steps"] = 100000;
  std::ofstream(d / "c.json") << cfg.dump(1);
  const test::Result v = test::spmopt("validate " + (d / "c.json").string());
  EXPECT_EQ(v.rc, 0) << v.err;  // a valid config: the size is the disk's business
  const test::Result r =
      test::spmopt("run " + (d / "c.json").string() + " --out " + (d / "o").string());
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("not enough disk space for the study's outputs: they need about"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("sweep.csv of 10000000000 points"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(" TB ("), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d / "o" / "study.sqlite"));
  fs::remove_all(d);
}

}  // namespace
}  // namespace spm::studies
