// libspm_pagmo.so: pagmo's hypervolume and NSGA-II for spm_optim (pagmo_module.hpp).
#include "pagmo_module.hpp"

#include <pagmo/algorithm.hpp>
#include <pagmo/algorithms/nsga2.hpp>
#include <pagmo/batch_evaluators/member_bfe.hpp>
#include <pagmo/bfe.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <pagmo/utils/hypervolume.hpp>
#include <string>
#include <utility>

namespace {

using spm::optim::detail::Nsga2Call;

/// pagmo's user-defined problem: the call's bounds and fitness (one point: a batch of one).
struct Udp {
  const Nsga2Call* call = nullptr;
  pagmo::vector_double fitness(const pagmo::vector_double& x) const {
    return call->batch_fitness(x);
  }
  pagmo::vector_double batch_fitness(const pagmo::vector_double& dvs) const {
    return call->batch_fitness(dvs);
  }
  bool has_batch_fitness() const { return true; }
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
  const pagmo::bfe bfe{pagmo::member_bfe{}};
  pagmo::nsga2 uda(call.generations, 0.95, 10., 0.01, 50., call.seed);
  uda.set_bfe(bfe);
  pagmo::population popu{prob, bfe, call.population, call.seed};
  popu = pagmo::algorithm{uda}.evolve(popu);
}

const spm::optim::detail::PagmoApi kApi{spm::optim::detail::kPagmoApiVersion, &hypervolume, &nsga2};

}  // namespace

extern "C" __attribute__((visibility("default"))) const spm::optim::detail::PagmoApi*
spm_pagmo_api() {
  return &kApi;
}
