// Core throughput: ns per trajectory sample (torque + condition number; with the split) and
// us per whole paper trajectory. Run: build/bench/bench_core
#include <benchmark/benchmark.h>

#include "spm/evaluate.hpp"
#include "spm/gradient.hpp"
#include "spm/paper.hpp"

namespace {

using namespace spm;

const std::vector<PoseSample>& paper_samples() {
  static const auto s = sample(HarmonicTrajectory::paper(), paper_time_grid());
  return s;
}

void run_samples(benchmark::State& state, bool split) {
  const Model model(paper_design());
  Data data(model);
  EvalOptions opts;
  opts.compute_split = split;
  opts.compute_angles = false;  // torque and condition number only; theta costs 3 atan2
  const auto& samples = paper_samples();
  for (auto _ : state) {
    for (const PoseSample& s : samples) {
      const SampleStatus st = evaluate_sample(model, data, s, opts);
      benchmark::DoNotOptimize(st);
      benchmark::DoNotOptimize(data.tau);
      benchmark::DoNotOptimize(data.cond);
    }
  }
  const double n = static_cast<double>(samples.size());
  state.counters["samples_per_s"] =
      benchmark::Counter(n, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["time_per_sample"] = benchmark::Counter(
      n, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_SampleTorqueAndCond(benchmark::State& state) { run_samples(state, false); }
void BM_SampleWithSplit(benchmark::State& state) { run_samples(state, true); }

void run_trajectory(benchmark::State& state, bool split, bool resample) {
  const Model model(paper_design());
  Data data(model);
  EvalOptions opts;
  opts.compute_split = split;
  const HarmonicTrajectory traj = HarmonicTrajectory::paper();
  for (auto _ : state) {
    if (resample) {
      const auto samples = sample(traj, paper_time_grid());
      benchmark::DoNotOptimize(evaluate_trajectory(model, data, samples, opts));
    } else {
      benchmark::DoNotOptimize(evaluate_trajectory(model, data, paper_samples(), opts));
    }
  }
  state.counters["designs_per_s"] =
      benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["time_per_trajectory"] = benchmark::Counter(
      1, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_PaperTrajectory(benchmark::State& state) { run_trajectory(state, false, false); }
void BM_PaperTrajectoryWithSplit(benchmark::State& state) { run_trajectory(state, true, false); }
void BM_PaperTrajectoryIncludingSampling(benchmark::State& state) {
  run_trajectory(state, true, true);
}

void BM_PaperTrajectoryGradient(benchmark::State& state) {
  // Exact design gradients (8 directions) of every metric and per-sample value, one thread.
  DesignParamsTpl<DesignDual> p = paper_design().cast<DesignDual>();
  p.alpha1.d[0] = p.alpha2.d[1] = p.beta.d[2] = p.gamma.d[3] = 1;
  p.radius.d[4] = p.rho1.d[5] = p.rho2.d[6] = p.rhoP.d[7] = 1;
  TrajectoryGradient g;
  const auto serial = [](std::size_t n, auto&& f) {
    for (std::size_t k = 0; k < n; ++k) f(k);
  };
  for (auto _ : state) {
    trajectory_gradient(p, paper_samples(), EvalOptions{}, g, serial);
    benchmark::DoNotOptimize(g.rms_torque);
  }
  state.counters["gradients_per_s"] =
      benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_ModelConstruction(benchmark::State& state) {
  const DesignParams p = paper_design();
  for (auto _ : state) benchmark::DoNotOptimize(Model(p));
}

}  // namespace

BENCHMARK(BM_SampleTorqueAndCond);
BENCHMARK(BM_SampleWithSplit);
BENCHMARK(BM_PaperTrajectory)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PaperTrajectoryWithSplit)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PaperTrajectoryIncludingSampling)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PaperTrajectoryGradient)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ModelConstruction);
BENCHMARK_MAIN();
