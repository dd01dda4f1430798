// Reading sampled Euler angles from CSV: good files and every kind of bad one, with file:line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "spm/evaluate.hpp"
#include "spm/studies/baseline.hpp"
#include "spm/studies/csv_trajectory.hpp"

namespace spm::studies {
namespace {

std::string write_temp(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "spm_csv_tests";
  std::filesystem::create_directories(dir);
  const auto path = dir / name;
  std::ofstream(path) << text;
  return path.string();
}

std::string error_of(const std::string& text) {
  const std::string path = write_temp("bad.csv", text);
  try {
    read_euler_csv(path);
  } catch (const CsvError& e) {
    return e.what();
  }
  return "no error";
}

TEST(CsvTrajectory, ReadsThePaperTrajectoryAndSplinesIt) {
  const EulerSamples s = read_euler_csv(SPM_TEST_DATA_DIR "/paper_trajectory_coarse.csv");
  ASSERT_EQ(s.t.size(), 131u);
  EXPECT_DOUBLE_EQ(s.t.back(), 6.5);
  const SplineTrajectory traj(s.t, s.x);
  // The spline of 0.05 s samples against the exact harmonic trajectory: the torques agree
  // to the spline's O(h^2) accuracy in the accelerations.
  const Model model(paper_baseline_design());
  Data d(model);
  const auto a = sample(traj, paper_time_grid());
  const auto b = sample(HarmonicTrajectory::paper(), paper_time_grid());
  const Evaluation ea = evaluate_trajectory(model, d, a, EvalOptions{});
  const Evaluation eb = evaluate_trajectory(model, d, b, EvalOptions{});
  ASSERT_TRUE(ea.feasible && eb.feasible);
  EXPECT_NEAR(ea.metrics.rms_torque_Nm, eb.metrics.rms_torque_Nm, 1e-4 * eb.metrics.rms_torque_Nm);
  EXPECT_NEAR(ea.metrics.max_cond, eb.metrics.max_cond, 1e-6);
}

TEST(CsvTrajectory, AnyColumnOrderCommentsAndExtraColumns) {
  const std::string path = write_temp("order.csv",
                                      "# comment\n\nphi_rad,extra,t_s,delta_rad,psi_rad\n"
                                      "0.2,x,0,0.3,0.1\n0.25,y,1,0.35,0.15\n");
  const EulerSamples s = read_euler_csv(path);
  ASSERT_EQ(s.t.size(), 2u);
  EXPECT_EQ(s.x[0][1], 0.15);
  EXPECT_EQ(s.x[1][0], 0.2);
  EXPECT_EQ(s.x[2][1], 0.35);
}

TEST(CsvTrajectory, BadFilesNameTheLineAndTheProblem) {
  EXPECT_NE(error_of("t_s,psi_rad,phi_rad\n0,0,0\n").find(":1: missing column(s) delta_rad"),
            std::string::npos);
  EXPECT_NE(error_of("t_s,psi_rad,phi_rad,delta_rad\n0,0,0,0\n1,0,nan,0\n")
                .find(":3: phi_rad = nan is not finite"),
            std::string::npos);
  EXPECT_NE(error_of("t_s,psi_rad,phi_rad,delta_rad\n0,0,0,0\n1,0,abc,0\n")
                .find(":3: phi_rad = 'abc' is not a number"),
            std::string::npos);
  EXPECT_NE(error_of("t_s,psi_rad,phi_rad,delta_rad\n0,0,0,0\n1,0,0,0\n0.5,0,0,0\n")
                .find(":4: t_s = 0.5 is not greater"),
            std::string::npos);
  EXPECT_NE(error_of("t_s,psi_rad,phi_rad,delta_rad\n0,0,0\n").find(":2: expected 4 fields, got 3"),
            std::string::npos);
  EXPECT_NE(error_of("t_s,psi_rad,phi_rad,delta_rad\n0,0,0,0\n").find("need at least 2 data rows"),
            std::string::npos);
  EXPECT_NE(error_of("").find("no header row"), std::string::npos);
  EXPECT_NE(error_of("t_s,t_s,psi_rad,phi_rad,delta_rad\n").find("appears twice"),
            std::string::npos);
  try {
    read_euler_csv("/nonexistent/file.csv");
    FAIL();
  } catch (const CsvError& e) {
    // A missing file has no line to name.
    EXPECT_EQ(std::string(e.what()).find("/nonexistent/file.csv: the file does not exist"), 0u)
        << e.what();
    EXPECT_EQ(std::string(e.what()).find(":0"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace spm::studies
