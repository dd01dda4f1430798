// The pagmo functions the optimizers use, behind a module loaded on first use (pagmo_module.cpp
// is built as libspm_pagmo.so, dlopen'ed by pagmo_loader.cpp). Loading libpagmo costs every
// process about 60 ms (its static tables, measured: an empty program linked with it takes
// 0.06 s), which a sweep, an evaluation or a test that never calls pagmo should not pay.
// The module holds pagmo glue only (no spmopt code): exceptions pass through it as C++
// exceptions (same compiler, same shared libstdc++).
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

namespace spm::optim::detail {

/// One NSGA-II run: pagmo::nsga2(generations, cr 0.95, eta_c 10, m 0.01, eta_m 50, seed) on a
/// population of `population` random points (seed) in [lower, upper], `objectives` objectives
/// from `batch_fitness`: the initial population and each generation's offspring at once
/// (pagmo's batch fitness evaluation, member_bfe), their decision vectors concatenated in
/// pagmo's order, their fitness vectors back the same way (called serially; pagmo draws the
/// same random numbers as with one point at a time).
struct Nsga2Call {
  std::vector<double> lower, upper;
  std::uint64_t objectives = 2;
  unsigned population = 8, generations = 1, seed = 0;
  std::function<std::vector<double>(const std::vector<double>&)> batch_fitness;
};

/// The module's functions.
struct PagmoApi {
  int version;  ///< kPagmoApiVersion of the module
  /// pagmo::hypervolume(points, false).compute(ref).
  double (*hypervolume)(const std::vector<std::vector<double>>& points,
                        const std::vector<double>& ref);
  void (*nsga2)(const Nsga2Call& call);
};

/// Bumped with any change of PagmoApi or Nsga2Call: a module of another version is refused.
inline constexpr int kPagmoApiVersion = 3;

/// The module's entry point (extern "C", unmangled: what dlsym looks up).
inline constexpr const char* kPagmoApiSymbol = "spm_pagmo_api";

/// The module, loaded on the first call (thread-safe); throws std::runtime_error naming the
/// paths tried and dlerror's reason when it cannot be loaded.
const PagmoApi& pagmo_api();

}  // namespace spm::optim::detail
