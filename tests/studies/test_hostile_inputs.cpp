// Issue 16, the tool under hostile input: deep nesting, endless or special files, oversized files
// and lines, paths that are not UTF-8. Each is refused up front with exit status 2 and a clear
// message, nothing written, and nothing blocks.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "cli_util.hpp"
#include "spm/studies/config.hpp"
#include "spm/studies/csv_trajectory.hpp"

namespace spm::studies {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

using test::Result;
using test::slurp;
using test::spmopt;
using test::temp_dir;

const std::string kConfigs = SPM_CONFIGS_DIR;

/// `s` in single quotes for the shell.
std::string quoted(const std::string& s) { return "'" + s + "'"; }

/// Runs the shell command `cmd` whose last word list is spmopt's (`cmd` ends with its
/// arguments): the exit code of spmopt, its output.
Result shell(const std::string& prefix, const std::string& args) {
  const fs::path d = temp_dir();
  const std::string cmd = prefix + " " + SPM_SPMOPT + " " + args + " > " + (d / "out").string() +
                          " 2> " + (d / "err").string();
  const int st = std::system(cmd.c_str());
  Result r{WIFEXITED(st) ? WEXITSTATUS(st) : -1, slurp(d / "out"), slurp(d / "err")};
  fs::remove_all(d);
  return r;
}

/// spmopt ARGS, killed after `seconds` (exit code 137) if it has not ended: a blocked read
/// fails the test instead of hanging it.
Result spmopt_within(int seconds, const std::string& args) {
  return shell("timeout -s KILL " + std::to_string(seconds), args);
}

/// The paper baseline config with the value at `pointer` replaced by `depth` nested arrays.
std::string deeply_nested(const std::string& pointer, std::size_t depth) {
  json cfg = json::parse(slurp(kConfigs + "/paper_baseline.json"));
  cfg[json::json_pointer(pointer)] = "@@DEEP@@";
  std::string text = cfg.dump(1);
  text.replace(text.find("\"@@DEEP@@\""), 10, std::string(depth, '[') + std::string(depth, ']'));
  return text;
}

/// An Euler-angle CSV config over `csv` (a file name relative to the config).
std::string csv_config(const std::string& csv) {
  json cfg = json::parse(slurp(kConfigs + "/paper_baseline.json"));
  cfg["trajectory"] = {{"kind", "csv"}, {"file", csv}, {"dt_s", 0.01}};
  cfg.erase("workspace");
  return cfg.dump(1);
}

TEST(HostileInputs, NestingOfAHundredThousandIsRefusedBeforeParsing) {
  for (const char* pointer : {"/study/kind", "/design/alpha1_deg", "/trajectory/psi"}) {
    const fs::path d = temp_dir();
    std::ofstream(d / "deep.json") << deeply_nested(pointer, 100000);
    for (const char* cmd : {"validate", "run"}) {
      const std::string args = std::string(cmd) + " " + (d / "deep.json").string() +
                               (cmd[0] == 'r' ? " --out " + (d / "out").string() : "");
      const Result r = spmopt(args);
      EXPECT_EQ(r.rc, 2) << pointer << " " << cmd << ": " << r.err;  // was 139 (SIGSEGV)
      EXPECT_NE(r.err.find("arrays and objects nested deeper than 256 levels at line "),
                std::string::npos)
          << pointer << " " << cmd << ": " << r.err;
      EXPECT_NE(r.err.find("the limit is 256"), std::string::npos) << r.err;
      EXPECT_LT(r.err.size(), 1000u) << pointer;
      EXPECT_FALSE(fs::exists(d / "out")) << pointer;
    }
    fs::remove_all(d);
  }
}

TEST(HostileInputs, NestingWithinTheLimitIsReportedWithTheValueCut) {
  // 254 arrays in the design block in the document: 256 levels, the limit, are parsed
  const fs::path d = temp_dir();
  std::ofstream(d / "deep.json") << deeply_nested("/design/alpha1_deg", 254);
  const Result r = spmopt("validate " + (d / "deep.json").string());
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("/design/alpha1_deg: expected a number (deg), got an array [[[["),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("[[[...\n"), std::string::npos) << r.err;
  EXPECT_LT(r.err.size(), 400u) << r.err;
  fs::remove_all(d);
}

TEST(HostileInputs, ALargeValueIsShownCut) {
  json cfg = json::parse(slurp(kConfigs + "/paper_baseline.json"));
  cfg["design"]["alpha1_deg"] = json::array();
  for (int k = 0; k < 200000; ++k) cfg["design"]["alpha1_deg"].push_back(k);
  cfg["study"]["kind"] = std::string(100000, 'x');
  const fs::path d = temp_dir();
  std::ofstream(d / "big.json") << cfg.dump();
  const Result r = spmopt("validate " + (d / "big.json").string());
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("got an array [0,1,2,3,"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("/study/kind: \"xxxx"), std::string::npos) << r.err.substr(0, 2000);
  EXPECT_LT(r.err.size(), 1000u) << r.err.substr(0, 2000);
  fs::remove_all(d);
}

TEST(HostileInputs, DevZeroIsRefusedBeforeReading) {
  for (const char* cmd : {"validate /dev/zero", "run /dev/zero --out /nonexistent-spmopt-out"}) {
    const Result r = spmopt(cmd);  // read 2.1 GB before failing
    EXPECT_EQ(r.rc, 2) << cmd;
    EXPECT_NE(r.err.find("/dev/zero"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("not a regular file (a character device)"), std::string::npos) << r.err;
  }
}

TEST(HostileInputs, FifoAndDirectoryAreRefusedWithoutBlocking) {
  const fs::path d = temp_dir();
  ASSERT_EQ(::mkfifo((d / "fifo.json").c_str(), 0600), 0);
  ASSERT_EQ(::mkfifo((d / "fifo.csv").c_str(), 0600), 0);
  std::ofstream(d / "csv.json") << csv_config("fifo.csv");
  // a blocked spmopt is killed (status 137): the test cannot hang
  Result r = spmopt_within(20, "validate " + (d / "fifo.json").string());
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("not a regular file (a FIFO)"), std::string::npos) << r.err;
  r = spmopt_within(20, "run " + (d / "csv.json").string() + " --out " + (d / "out").string());
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("fifo.csv: not a regular file (a FIFO)"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d / "out"));
  r = spmopt_within(20, "validate " + d.string());
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("not a regular file (a directory)"), std::string::npos) << r.err;
  fs::remove_all(d);
}

TEST(HostileInputs, AConfigOverSixteenMebibytesIsRefused) {
  const fs::path d = temp_dir();
  std::ofstream(d / "big.json") << "{";
  fs::resize_file(d / "big.json", (16u << 20) + 1);  // sparse: instant
  const Result r = spmopt("validate " + (d / "big.json").string());
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("the config file is 16777217 bytes; the limit is 16 MiB"), std::string::npos)
      << r.err;
  fs::remove_all(d);
}

TEST(HostileInputs, ACsvOverOneGibibyteIsRefused) {
  const fs::path d = temp_dir();
  std::ofstream(d / "big.csv") << "t_s,psi_rad,phi_rad,delta_rad\n";
  fs::resize_file(d / "big.csv", (std::uintmax_t{1} << 30) + 1);  // sparse
  std::ofstream(d / "cfg.json") << csv_config("big.csv");
  const Result r = spmopt("validate " + (d / "cfg.json").string());
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("big.csv: the CSV file is 1073741825 bytes; the limit is 1 GiB"),
            std::string::npos)
      << r.err;
  fs::remove_all(d);
}

TEST(HostileInputs, AnOverlongCsvLineIsRefusedAtItsLine) {
  const fs::path d = temp_dir();
  std::ofstream(d / "long.csv") << "t_s,psi_rad,phi_rad,delta_rad\n0,0,0,0\n"
                                << std::string(10 << 20, '1') << ",0,0,0\n";
  std::ofstream(d / "oneline.csv") << std::string(20 << 20, ',');  // no line end at all
  std::ofstream(d / "long.json") << csv_config("long.csv");
  std::ofstream(d / "oneline.json") << csv_config("oneline.csv");
  Result r = spmopt("run " + (d / "long.json").string() + " --out " + (d / "out").string());
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("long.csv:3: the line is longer than 65536 bytes, the limit for one line"),
            std::string::npos)
      << r.err.substr(0, 2000);
  EXPECT_LT(r.err.size(), 1000u);
  EXPECT_FALSE(fs::exists(d / "out"));
  r = spmopt("validate " + (d / "oneline.json").string());
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("oneline.csv:1: the line is longer than 65536 bytes"), std::string::npos)
      << r.err.substr(0, 2000);
  fs::remove_all(d);
}

TEST(HostileInputs, ALineOfSixtyFourKibibytesIsRead) {
  // the limit itself is allowed: a long comment line
  std::string text = "t_s,psi_rad,phi_rad,delta_rad\n#" + std::string(65535, 'c') + "\n";
  for (int k = 0; k < 5; ++k) text += std::to_string(0.1 * k) + ",0,0,0\n";
  std::istringstream in(text);
  EXPECT_EQ(read_euler_csv(in, "mem.csv").t.size(), 5u);
}

TEST(HostileInputs, AnOutFolderNotInUtf8IsRefusedBeforeAnyWork) {
  const fs::path d = temp_dir();
  const std::string out = (d /
                           "bad\xff"
                           "dir")
                              .string();
  // was: the whole study ran, then "internal error: type_error.316" and nothing written
  const Result r = spmopt("run " + kConfigs + "/paper_baseline.json --out " + quoted(out));
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("bad\\xffdir is not valid UTF-8"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\xff'), std::string::npos) << "the raw byte is printed";
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(fs::is_empty(d));
  fs::remove_all(d);
}

TEST(HostileInputs, AConfigPathNotInUtf8IsRefused) {
  const fs::path d = temp_dir();
  fs::create_directory(d /
                       "bad\xff"
                       "dir");
  fs::copy_file(kConfigs + "/paper_baseline.json", d /
                                                       "bad\xff"
                                                       "dir" /
                                                       "cfg.json");
  Result r = spmopt("validate " + quoted((d /
                                          "bad\xff"
                                          "dir" /
                                          "cfg.json")
                                             .string()));
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("bad\\xffdir/cfg.json is not valid UTF-8"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find('\xff'), std::string::npos) << "the raw byte is printed";
  // relative to a working folder that is not UTF-8: its absolute path is not either
  r = shell("cd " +
                quoted((d / "bad\xff"
                            "dir")
                           .string()) +
                " &&",
            "run cfg.json --out " + (d / "out").string());
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("bad\\xffdir/cfg.json is not valid UTF-8"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(d / "out"));
  fs::remove_all(d);
}

TEST(HostileInputs, ATrajectoryPathNotInUtf8IsAConfigError) {
  try {
    parse_config_text(csv_config("t.csv"), "cfg.json",
                      "/tmp/bad\xff"
                      "dir");
    FAIL() << "accepted";
  } catch (const ConfigError& e) {
    ASSERT_EQ(e.issues().size(), 1u) << e.what();
    EXPECT_EQ(e.issues()[0].path, "/trajectory/file");
    EXPECT_NE(e.issues()[0].message.find("/tmp/bad\\xffdir/t.csv is not valid UTF-8"),
              std::string::npos)
        << e.issues()[0].message;
  }
}

TEST(HostileInputs, ControlAndInvalidBytesInMessagesAreEscaped) {
  const fs::path d = temp_dir();
  std::ofstream(d / "cells.csv") << "t_s,psi_rad,phi_rad,delta_rad\n0,0,0,0\n1,\x01\xff,0,0\n";
  std::ofstream(d / "cfg.json") << csv_config("cells.csv");
  Result r = spmopt("validate " + (d / "cfg.json").string());
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("cells.csv:3: psi_rad = '\\x01\\xff' is not a number"), std::string::npos)
      << r.err;
  r = spmopt("validate " + quoted((d / "no\nsuch.json").string()));
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("no\\nsuch.json"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("the file does not exist"), std::string::npos) << r.err;
  fs::remove_all(d);
}

TEST(HostileInputs, AValidConfigStillRuns) {
  const fs::path d = temp_dir();
  fs::copy_file(std::string(SPM_TEST_DATA_DIR) + "/paper_trajectory_coarse.csv", d / "t.csv");
  std::ofstream(d / "cfg.json") << csv_config("t.csv");
  Result r = spmopt("run " + (d / "cfg.json").string() + " --quiet --out " + (d / "out").string());
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(fs::exists(d / "out" / "summary.json"));
  r = spmopt("run " + kConfigs + "/paper_baseline.json --quiet --out " + (d / "out2").string());
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(fs::exists(d / "out2" / "summary.json"));
  fs::remove_all(d);
}

}  // namespace
}  // namespace spm::studies
