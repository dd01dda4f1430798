// libFuzzer target over the trajectory CSV reader: the input is a CSV file's text, read by
// read_euler_csv (the stream overload the file reader uses) and, when accepted, splined as
// make_trajectory does and evaluated at its ends and middle; then the same as a quaternion file
// (read_quaternion_csv, QuaternionTrajectory). CsvError is the expected outcome
// of bad input; any other exception, a crash, a hang or a sanitizer report is a finding.
// The seeds: corpus/csv, then tests/data with its CSV files (seed_dirs.hpp).
#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <sstream>
#include <string>

#include "seed_dirs.hpp"
#include "spm/studies/csv_trajectory.hpp"
#include "spm/trajectory.hpp"

extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv) {
  spm::fuzz::add_seed_dirs(argc, argv);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    spm::studies::EulerSamples s = spm::studies::read_euler_csv(in, "fuzz.csv");
    if (s.t.size() < 2) {
      std::fprintf(stderr, "read_euler_csv accepted %zu rows\n", s.t.size());
      std::abort();
    }
    const spm::SplineTrajectory traj(std::move(s.t), std::move(s.x));
    Eigen::Vector3d x, xd, xdd;
    for (const double t : {traj.t_min(), 0.5 * (traj.t_min() + traj.t_max()), traj.t_max()})
      traj.evaluate(t, x, xd, xdd);
  } catch (const spm::studies::CsvError&) {
  } catch (const std::exception& e) {
    std::fprintf(stderr, "unexpected exception (not CsvError): %s\n", e.what());
    std::abort();
  }
  // The same text as a quaternion file: accepted means a trajectory with finite poses.
  std::istringstream qin(std::string(reinterpret_cast<const char*>(data), size));
  try {
    spm::studies::QuaternionSamples s = spm::studies::read_quaternion_csv(qin, "fuzz.csv");
    const spm::QuaternionTrajectory traj(std::move(s.t), std::move(s.q));
    for (const double t : {traj.t_min(), 0.5 * (traj.t_min() + traj.t_max()), traj.t_max()}) {
      const spm::PoseSample p = traj.pose(t);
      if (!p.Rp.allFinite() || !p.omega.allFinite() || !p.omegadot.allFinite()) {
        std::fprintf(stderr, "a quaternion file gave a non-finite pose at t = %g\n", t);
        std::abort();
      }
    }
  } catch (const spm::studies::CsvError&) {
  } catch (const std::exception& e) {
    std::fprintf(stderr, "unexpected exception from the quaternion reader: %s\n", e.what());
    std::abort();
  }
  return 0;
}
