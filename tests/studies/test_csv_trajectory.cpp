// Reading sampled Euler angles from CSV: good files and every kind of bad one, with file:line.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "spm/evaluate.hpp"
#include "spm/paper.hpp"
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
  const Model model(paper_design());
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

TEST(CsvTrajectory, AMissingFileSuggestsASimilarNameAndTimesInMillisecondsAreNoticed) {
  const std::string real = write_temp("tilt_motion.csv", "t_s,psi_rad,phi_rad,delta_rad\n");
  const std::string dir = std::filesystem::path(real).parent_path().string();
  try {
    read_euler_csv(dir + "/tilt_moiton.csv");
    FAIL();
  } catch (const CsvError& e) {
    EXPECT_NE(std::string(e.what()).find("did you mean tilt_motion.csv?"), std::string::npos)
        << e.what();
  }
  try {  // nothing alike: no suggestion
    read_euler_csv(dir + "/zzzzzzzzzzzzzzzzzz.csv");
    FAIL();
  } catch (const CsvError& e) {
    EXPECT_EQ(std::string(e.what()).find("did you mean"), std::string::npos) << e.what();
  }
  // 10 ms steps written as milliseconds, over 2 s: warned; the same in seconds: not.
  std::vector<double> ms, s;
  for (int k = 0; k <= 200; ++k) {
    ms.push_back(10.0 * k);
    s.push_back(0.01 * k);
  }
  EXPECT_NE(milliseconds_warning(ms).find("milliseconds"), std::string::npos);
  EXPECT_EQ(milliseconds_warning(s), "");
  // Integer times of a short file (seconds, 1 s apart, 30 s): not taken for milliseconds.
  std::vector<double> coarse;
  for (int k = 0; k <= 30; ++k) coarse.push_back(k);
  EXPECT_EQ(milliseconds_warning(coarse), "");
}

TEST(CsvTrajectory, QuaternionFilesAreReadAndBadQuaternionsNamedAtTheirLine) {
  std::istringstream good(
      "t_s,qx,qy,qz,qw\n0,0,0,0,1\n0.5,0.0998334166,0,0,0.995004165\n"
      "1,0.1986693308,0,0,0.9800665778\n");
  const QuaternionSamples q = read_quaternion_csv(good, "good.csv");
  ASSERT_EQ(q.t.size(), 3u);
  EXPECT_EQ(q.q[0][2], 0.9800665778);  // qw, whatever the column order
  EXPECT_EQ(q.q[1][1], 0.0998334166);
  std::istringstream bad("t_s,qw,qx,qy,qz\n0,1,0,0,0\n0.5,1,0,0,0\n1,0,0,0,0\n");
  try {
    read_quaternion_csv(bad, "bad.csv");
    FAIL();
  } catch (const CsvError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("bad.csv:4: ", 0), 0u) << e.what();
  }
}

}  // namespace
}  // namespace spm::studies
