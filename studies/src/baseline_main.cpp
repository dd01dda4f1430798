// Evaluates the paper baseline on the paper trajectory and prints the result.
#include <exception>
#include <iostream>

#include "spm/studies/baseline.hpp"

int main() {
  try {
    const spm::Model model(spm::studies::paper_baseline_design());
    const auto samples =
        spm::sample(spm::HarmonicTrajectory::paper(), spm::studies::paper_time_grid());
    spm::Data data(model);
    spm::TimeSeries series;
    const auto ev = spm::evaluate_trajectory(model, data, samples, spm::EvalOptions{}, &series);
    std::cout << "spmopt " << SPM_VERSION << ": paper baseline on the paper trajectory\n";
    spm::studies::print_evaluation(std::cout, model, ev, series);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
}
