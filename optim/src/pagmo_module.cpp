// libspm_pagmo.so: pagmo's hypervolume and NSGA-II for spm_optim (pagmo_module.hpp).
#include "pagmo_module.hpp"

#include <pagmo/algorithm.hpp>
#include <pagmo/algorithms/nsga2.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <pagmo/utils/hypervolume.hpp>
#include <string>
#include <utility>

namespace {

using spm::optim::detail::Nsga2Call;

/// pagmo's user-defined problem: the call's bounds and fitness.
struct Udp {
  const Nsga2Call* call = nullptr;
  pagmo::vector_double fitness(const pagmo::vector_double& x) const { return call->fitness(x); }
  std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const {
    return {call->lower, call->upper};
  }
  pagmo::vector_double::size_type get_nobj() const { return call->objectives; }
  std::string get_name() const { return "spmopt design problem"; }
};

double hypervolume(const std::vector<std::vector<double>>& points, const std::vector<double>& ref) {
  const pagmo::hypervolume hv(points, false);
  return hv.compute(ref);
}

void nsga2(const Nsga2Call& call) {
  const pagmo::problem prob{Udp{&call}};
  pagmo::population popu{prob, call.population, call.seed};
  const pagmo::algorithm algo{pagmo::nsga2(call.generations, 0.95, 10., 0.01, 50., call.seed)};
  popu = algo.evolve(popu);
}

const spm::optim::detail::PagmoApi kApi{spm::optim::detail::kPagmoApiVersion, &hypervolume, &nsga2};

}  // namespace

extern "C" __attribute__((visibility("default"))) const spm::optim::detail::PagmoApi*
spm_pagmo_api() {
  return &kApi;
}
