// Core throughput: ns per trajectory sample (torque + condition number; with the split) and
// us per whole paper trajectory. Run: build/bench/bench_core
#include <benchmark/benchmark.h>

#include <numbers>

#include "spm/evaluate.hpp"
#include "spm/gradient.hpp"
#include "spm/paper.hpp"
#include "spm/workspace.hpp"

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

/// The vectorized kernel alone (spm/simd.hpp) over the paper samples, packed once: what
/// evaluate_sample computes, kBlock samples per call, with the processor's best instruction set.
void run_kernel(benchmark::State& state, bool split) {
  const Model model(paper_design());
  const SimdIsa isa = resolve_simd_isa(SimdIsa::Auto);
  state.SetLabel(to_string(isa));
  if (isa == SimdIsa::Scalar) {
    state.SkipWithError("no vectorized kernel on this machine");
    return;
  }
  const auto& samples = paper_samples();
  // The blocks, packed as evaluate_trajectory packs them.
  std::vector<simd::Block> blocks((samples.size() + simd::kBlock - 1) / simd::kBlock);
  for (std::size_t k = 0; k < blocks.size() * simd::kBlock; ++k) {
    const PoseSample& s = samples[std::min(k, samples.size() - 1)];
    simd::Block& b = blocks[k / simd::kBlock];
    const std::size_t j = k % simd::kBlock;
    simd_pack_sample(b, static_cast<int>(j), s);
  }
  simd::ModelConsts c = simd_model_consts(model, EvalOptions{});
  for (auto _ : state) {
    for (simd::Block& b : blocks) {
      simd::evaluate_block(isa, c, b, simd::kBlock, split);
      benchmark::DoNotOptimize(b.out[simd::kTau][0]);
    }
  }
  const double n = static_cast<double>(blocks.size() * simd::kBlock);
  state.counters["samples_per_s"] =
      benchmark::Counter(n, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["time_per_sample"] = benchmark::Counter(
      n, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}
void BM_VectorizedSampleTorqueAndCond(benchmark::State& state) { run_kernel(state, false); }
void BM_VectorizedSampleWithSplit(benchmark::State& state) { run_kernel(state, true); }

void run_trajectory(benchmark::State& state, bool split, bool resample,
                    SimdIsa isa = SimdIsa::Auto) {
  const Model model(paper_design());
  Data data(model);
  EvalOptions opts;
  opts.compute_split = split;
  opts.simd = isa;
  state.SetLabel(to_string(resolve_simd_isa(isa)));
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
void BM_PaperTrajectoryScalar(benchmark::State& state) {
  run_trajectory(state, false, false, SimdIsa::Scalar);
}
void BM_PaperTrajectoryWithSplitScalar(benchmark::State& state) {
  run_trajectory(state, true, false, SimdIsa::Scalar);
}
void BM_PaperTrajectoryIncludingSampling(benchmark::State& state) {
  run_trajectory(state, true, true);
}

/// The exact 8-direction gradient of the paper trajectory's metrics with GradientRequest `want`
/// (all of them, or what a problem that names no clearance or split metric asks for).
void gradient_bench(benchmark::State& state, const GradientRequest& want) {
  DesignParamsTpl<DesignDual> p = paper_design().cast<DesignDual>();
  p.alpha1.d[0] = p.alpha2.d[1] = p.beta.d[2] = p.gamma.d[3] = 1;
  p.radius.d[4] = p.rho1.d[5] = p.rho2.d[6] = p.rhoP.d[7] = 1;
  TrajectoryGradient g;
  const auto serial = [](std::size_t n, auto&& f) {
    for (std::size_t k = 0; k < n; ++k) f(k);
  };
  for (auto _ : state) {
    trajectory_gradient(p, paper_samples(), EvalOptions{}, g, serial, best_gradient_isa(), want);
    benchmark::DoNotOptimize(g.rms_torque);
  }
  state.counters["gradients_per_s"] =
      benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}
void BM_PaperTrajectoryGradientNoClearance(benchmark::State& state) {
  gradient_bench(state, GradientRequest{false, true});
}
void BM_PaperTrajectoryGradientNoClearanceNoSplit(benchmark::State& state) {
  gradient_bench(state, GradientRequest{false, false});
}

void BM_PaperTrajectoryGradient(benchmark::State& state) {
  // Exact design gradients (8 directions) of every metric and per-sample value, one thread.
  gradient_bench(state, GradientRequest{});
}

/// What a sweep (studies/src/sweep_study.cpp, run_sweep) computes per design, one design per
/// iteration in turn over the grid of configs/atlas_alpha1_alpha2.json at 60 x 60 steps (alpha1,
/// alpha2 from 60 to 120 deg, visited with a stride of 2227 points, about 3600 / golden ratio
/// and coprime to 3600, so that any run of iterations spreads over the grid; beta 45, gamma 30 deg,
/// radius 0.15 m, densities 0.432, 0.432 kg/m and 2700 kg/m^3): the model and its workspace, the
/// paper trajectory (651 samples, with the split; sampled once, as the sweep samples a short
/// trajectory once) up to its first infeasible sample, and the workspace GCI, reachable share and
/// link clearance over 500 orientations (tilt up to 30 deg, torsion +-30 deg), default EvalOptions
/// as the config's. Not the store's row nor the outputs. Compare its time with the sweep's wall
/// time per design on one thread.
void BM_SweepDesign(benchmark::State& state) {
  constexpr double deg = std::numbers::pi / 180.0;
  constexpr int kSteps = 60;
  DesignParams p = paper_design();
  p.radius = 0.15;
  p.rho1 = p.rho2 = 0.432;
  p.rhoP = 2700;
  const EvalOptions opts;
  WorkspaceRegion region;
  region.tilt_max = 30 * deg;
  region.torsion_lo = -30 * deg;
  region.torsion_hi = 30 * deg;
  region.samples = 500;
  const std::vector<Eigen::Matrix3d> orientations = workspace_orientations(region);
  const std::vector<std::uint32_t> order = workspace_visit_order(orientations);  // as the sweep
  const auto& samples = paper_samples();
  state.SetLabel(to_string(resolve_simd_isa(opts.simd)));
  std::size_t idx = 0;
  for (auto _ : state) {
    const int k1 = static_cast<int>(idx / kSteps), k2 = static_cast<int>(idx % kSteps);
    idx = (idx + 2227) % (kSteps * kSteps);
    p.alpha1 = (60.0 + 60.0 * k1 / (kSteps - 1)) * deg;  // as SweepAxis::value and its degrees
    p.alpha2 = (60.0 + 60.0 * k2 / (kSteps - 1)) * deg;
    const Model model(p);
    Data data(model);
    benchmark::DoNotOptimize(evaluate_trajectory(model, data, samples, opts));
    benchmark::DoNotOptimize(workspace_gci(model, data, orientations, opts, order));
  }
  state.counters["designs_per_s"] =
      benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["time_per_design"] = benchmark::Counter(
      1, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_ModelConstruction(benchmark::State& state) {
  const DesignParams p = paper_design();
  for (auto _ : state) benchmark::DoNotOptimize(Model(p));
}

}  // namespace

BENCHMARK(BM_SampleTorqueAndCond);
BENCHMARK(BM_SampleWithSplit);
BENCHMARK(BM_VectorizedSampleTorqueAndCond);
BENCHMARK(BM_VectorizedSampleWithSplit);
BENCHMARK(BM_PaperTrajectory)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PaperTrajectoryWithSplit)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PaperTrajectoryScalar)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PaperTrajectoryWithSplitScalar)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PaperTrajectoryIncludingSampling)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PaperTrajectoryGradient)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PaperTrajectoryGradientNoClearance)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PaperTrajectoryGradientNoClearanceNoSplit)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SweepDesign)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ModelConstruction);
BENCHMARK_MAIN();
