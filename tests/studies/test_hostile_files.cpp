// The output folder under hostile files (issue 16): inputs of the study named like its outputs,
// symlinks at the temporary names, leftovers of a killed run.
#include <gtest/gtest.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <stdexcept>
#include <string>

#include "cli_util.hpp"
#include "spm/studies/output.hpp"

namespace spm::studies {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

using test::Result;
using test::slurp;
using test::spmopt;
using test::temp_dir;

const std::string kConfigs = SPM_CONFIGS_DIR;

/// The small evaluate study: paper_baseline at dt 0.05 s, no workspace; a CSV trajectory when
/// `csv_file` is given (relative to the config's folder).
json small_config(const std::string& csv_file = "") {
  json cfg = json::parse(slurp(kConfigs + "/paper_baseline.json"));
  cfg.erase("workspace");
  cfg["trajectory"]["dt_s"] = 0.05;
  if (!csv_file.empty()) cfg["trajectory"] = {{"kind", "csv"}, {"file", csv_file}, {"dt_s", 0.05}};
  return cfg;
}

const std::string kTrajectory = slurp(SPM_TEST_DATA_DIR "/paper_trajectory_coarse.csv");

/// `spmopt run CONFIG --quiet --out OUT` plus `extra`.
Result run(const fs::path& config, const fs::path& out, const std::string& extra = "") {
  return spmopt("run " + config.string() + " --quiet --out " + out.string() + " " + extra);
}

/// The names in `dir`.
std::set<std::string> names_in(const fs::path& dir) {
  std::set<std::string> s;
  for (const auto& e : fs::directory_iterator(dir)) s.insert(e.path().filename().string());
  return s;
}

TEST(HostileFiles, TrajectoryCsvNamedLikeAnOutputIsRefused) {
  const fs::path d = temp_dir();
  fs::create_directories(d / "o");
  std::ofstream(d / "o" / "timeseries.csv") << kTrajectory;
  std::ofstream(d / "cfg.json") << small_config("o/timeseries.csv").dump(1);
  for (const char* mode : {"--force", "--resume", ""}) {
    const Result r = run(d / "cfg.json", d / "o", mode);
    EXPECT_EQ(r.rc, 2) << mode << ": " << r.err;
    EXPECT_NE(r.err.find("the trajectory CSV " + (d / "o" / "timeseries.csv").string() + " is " +
                         (d / "o" / "timeseries.csv").string() + ", an output the run writes"),
              std::string::npos)
        << mode << ": " << r.err;
    EXPECT_EQ(slurp(d / "o" / "timeseries.csv"), kTrajectory) << mode;
    EXPECT_EQ(names_in(d / "o"), std::set<std::string>{"timeseries.csv"}) << mode;  // no write
  }
  // A symlink outside the folder that points to it, and the folder reached through a symlink.
  fs::create_symlink(d / "o" / "timeseries.csv", d / "link.csv");
  std::ofstream(d / "link.json") << small_config("link.csv").dump(1);
  Result r = run(d / "link.json", d / "o", "--force");
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("the trajectory CSV " + (d / "link.csv").string() + " is "),
            std::string::npos)
      << r.err;
  fs::create_directory_symlink(d / "o", d / "olink");
  r = run(d / "cfg.json", d / "olink", "--force");
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_EQ(slurp(d / "o" / "timeseries.csv"), kTrajectory);
  // A trajectory named like a leftover temporary file, which --resume would delete.
  std::ofstream(d / "o" / "front.csv.tmp.12345") << kTrajectory;
  std::ofstream(d / "tmp.json") << small_config("o/front.csv.tmp.12345").dump(1);
  r = run(d / "tmp.json", d / "o", "--resume");
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("a leftover temporary file"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(d / "o" / "front.csv.tmp.12345"), kTrajectory);
  // The same trajectory elsewhere in the folder, under a name the run does not touch: it runs.
  fs::create_directories(d / "o2");
  std::ofstream(d / "o2" / "traj.csv") << kTrajectory;
  std::ofstream(d / "ok.json") << small_config("o2/traj.csv").dump(1);
  r = run(d / "ok.json", d / "o2", "--force");
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(slurp(d / "o2" / "traj.csv"), kTrajectory);
  EXPECT_TRUE(fs::exists(d / "o2" / "timeseries.csv"));
  fs::remove_all(d);
}

TEST(HostileFiles, ConfigNamedLikeAnOutputIsRefused) {
  const fs::path d = temp_dir();
  fs::create_directories(d / "o");
  const std::string text = small_config().dump(1);
  std::ofstream(d / "o" / "summary.json") << text;
  for (const char* mode : {"--force", "--resume"}) {
    const Result r = run(d / "o" / "summary.json", d / "o", mode);
    EXPECT_EQ(r.rc, 2) << mode << ": " << r.err;
    EXPECT_NE(r.err.find("the config " + (d / "o" / "summary.json").string() + " is " +
                         (d / "o" / "summary.json").string()),
              std::string::npos)
        << mode << ": " << r.err;
    EXPECT_EQ(slurp(d / "o" / "summary.json"), text) << mode;
    EXPECT_EQ(names_in(d / "o"), std::set<std::string>{"summary.json"}) << mode;
  }
  // Through a symlink from outside, and named like the store.
  fs::create_symlink(d / "o" / "summary.json", d / "cfg.json");
  Result r = run(d / "cfg.json", d / "o", "--force");
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_EQ(slurp(d / "o" / "summary.json"), text);
  fs::create_directories(d / "s");
  std::ofstream(d / "s" / "study.sqlite") << text;
  r = run(d / "s" / "study.sqlite", d / "s", "--force");
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("a file of the study store"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(d / "s" / "study.sqlite"), text);
  fs::remove_all(d);
}

TEST(HostileFiles, SymlinksAtTheTemporaryNamesReachNothing) {
  const fs::path d = temp_dir();
  std::ofstream(d / "cfg.json") << small_config().dump(1);
  ASSERT_EQ(run(d / "cfg.json", d / "ref").rc, 0);
  fs::create_directories(d / "o");
  std::ofstream(d / "victim.txt") << "victim";
  // The shell's $$ is the pid spmopt runs as after exec: every temporary name it would use
  // first is a symlink, to a file that exists or to one that does not.
  const std::string o = (d / "o").string(), victim = (d / "victim.txt").string();
  const std::string cmd = "sh -c 'for f in summary.json timeseries.csv; do ln -s " + victim + " " +
                          o + "/$f.tmp.$$; done; ln -s " + (d / "absent").string() + " " + o +
                          "/report.html.tmp.$$; ln -s " + victim + " " + o +
                          "/.spmopt-write-test.$$; exec " + SPM_SPMOPT + " run " +
                          (d / "cfg.json").string() + " --quiet --out " + o + "' 2>/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_EQ(slurp(d / "victim.txt"), "victim");
  EXPECT_FALSE(fs::exists(fs::symlink_status(d / "absent")));
  for (const char* f : {"summary.json", "timeseries.csv", "report.html"})
    EXPECT_TRUE(fs::is_regular_file(fs::symlink_status(d / "o" / f))) << f;
  EXPECT_EQ(slurp(d / "o" / "timeseries.csv"), slurp(d / "ref" / "timeseries.csv"));
  std::size_t links = 0;
  for (const auto& e : fs::directory_iterator(d / "o")) {
    const std::string n = e.path().filename().string();
    if (n.find(".tmp.") != std::string::npos || n.rfind(".spmopt-write-test.", 0) == 0) {
      EXPECT_TRUE(fs::is_symlink(e.symlink_status())) << n;  // only the planted ones
      ++links;
    }
  }
  EXPECT_EQ(links, 4u);
  // --resume removes the planted symlinks, and only them: their targets stay.
  ASSERT_EQ(run(d / "cfg.json", d / "o", "--resume").rc, 0);
  EXPECT_EQ(slurp(d / "victim.txt"), "victim");
  EXPECT_EQ(names_in(d / "o"), names_in(d / "ref"));
  fs::remove_all(d);
}

TEST(HostileFiles, WriteFileAtomicNeverFollowsTheTemporaryName) {
  const fs::path d = temp_dir();
  std::ofstream(d / "victim.txt") << "victim";
  const std::string tmp = (d / "out.json").string() + ".tmp." + std::to_string(::getpid());
  fs::create_symlink(d / "victim.txt", tmp);
  write_file_atomic((d / "out.json").string(), "new content\n");
  EXPECT_EQ(slurp(d / "victim.txt"), "victim");
  EXPECT_EQ(slurp(d / "out.json"), "new content\n");
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(tmp)));  // not ours: left as it was
  EXPECT_EQ(names_in(d),
            (std::set<std::string>{"victim.txt", "out.json", fs::path(tmp).filename().string()}));
  // A symlink at the target itself is replaced, its target kept.
  fs::create_symlink(d / "victim.txt", d / "linked.json");
  write_file_atomic((d / "linked.json").string(), "x");
  EXPECT_FALSE(fs::is_symlink(fs::symlink_status(d / "linked.json")));
  EXPECT_EQ(slurp(d / "linked.json"), "x");
  EXPECT_EQ(slurp(d / "victim.txt"), "victim");
  // Errors name the path and the reason, and leave no temporary file.
  fs::create_directories(d / "a_dir");
  std::ofstream(d / "a_dir" / "keep") << "k";
  try {
    write_file_atomic((d / "a_dir").string(), "x");
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot rename " + (d / "a_dir").string() + ".tmp."),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("Is a directory"), std::string::npos) << e.what();
  }
  try {
    write_file_atomic((d / "missing" / "f.json").string(), "x");
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot create " + (d / "missing" / "f.json").string()),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("No such file or directory"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(names_in(d), (std::set<std::string>{"victim.txt", "out.json", "linked.json", "a_dir",
                                                fs::path(tmp).filename().string()}));
  fs::remove_all(d);
}

TEST(HostileFiles, WriteFileAtomicReportsAFailedWriteAndKeepsTheOldFile) {
  // A file size limit makes write() stop short, then fail (EFBIG), as a full disk would.
  const fs::path d = temp_dir();
  const std::string path = (d / "summary.json").string();
  write_file_atomic(path, "old\n");
  rlimit old{};
  ASSERT_EQ(::getrlimit(RLIMIT_FSIZE, &old), 0);
  void (*old_handler)(int) = std::signal(SIGXFSZ, SIG_IGN);
  rlimit small = old;
  small.rlim_cur = 4096;
  ASSERT_EQ(::setrlimit(RLIMIT_FSIZE, &small), 0);
  std::string what;
  try {
    write_file_atomic(path, std::string(10000, 'x'));
  } catch (const std::runtime_error& e) {
    what = e.what();
  }
  ::setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, old_handler);
  EXPECT_NE(what.find("cannot write " + path + ".tmp." + std::to_string(::getpid()) + ": " +
                      std::strerror(EFBIG)),
            std::string::npos)
      << what;
  EXPECT_EQ(slurp(path), "old\n");
  EXPECT_EQ(names_in(d), std::set<std::string>{"summary.json"});  // the temporary removed
  fs::remove_all(d);
}

TEST(HostileFiles, LeftoverTemporariesAreRemovedByForceAndResume) {
  const fs::path d = temp_dir();
  std::ofstream(d / "cfg.json") << small_config().dump(1);
  ASSERT_EQ(run(d / "cfg.json", d / "o").rc, 0);
  const std::set<std::string> clean = names_in(d / "o");
  const std::string timeseries = slurp(d / "o" / "timeseries.csv");
  std::ofstream(d / "victim.txt") << "victim";
  for (const char* mode : {"--force", "--resume"}) {
    std::ofstream(d / "o" / "front.csv.tmp.12345") << "truncat";
    std::ofstream(d / "o" / ".spmopt-write-test.777").flush();
    fs::create_symlink(d / "victim.txt", d / "o" / "summary.json.tmp.99");
    std::ofstream(d / "o" / "notes.txt") << "mine";
    std::ofstream(d / "o" / "front.csv.tmp.12x") << "not the tool's naming";
    std::ofstream(d / "o" / "notes.txt.tmp.5") << "not an output of the tool";
    fs::create_directories(d / "o" / "history.csv.tmp.6" / "inside");  // a folder: stays
    const Result r = run(d / "cfg.json", d / "o", mode);
    ASSERT_EQ(r.rc, 0) << mode << ": " << r.err;
    std::set<std::string> expect = clean;
    expect.insert({"notes.txt", "front.csv.tmp.12x", "notes.txt.tmp.5", "history.csv.tmp.6"});
    EXPECT_EQ(names_in(d / "o"), expect) << mode;
    EXPECT_EQ(slurp(d / "o" / "notes.txt"), "mine");
    EXPECT_EQ(slurp(d / "victim.txt"), "victim");
    EXPECT_TRUE(fs::exists(d / "o" / "history.csv.tmp.6" / "inside"));
    EXPECT_EQ(slurp(d / "o" / "timeseries.csv"), timeseries) << mode;  // the same outputs
    for (const char* f : {"front.csv.tmp.12x", "notes.txt.tmp.5", "notes.txt"})
      fs::remove(d / "o" / f);
    fs::remove_all(d / "o" / "history.csv.tmp.6");
  }
  fs::remove_all(d);
}

TEST(HostileFiles, ToolTemporaryNaming) {
  for (const char* n : {"front.csv.tmp.12345", "summary.json.tmp.1", ".spmopt-write-test.777",
                        "all_evaluations.csv.tmp.0042"})
    EXPECT_TRUE(is_tool_temporary(n)) << n;
  for (const char* n : {"front.csv.tmp.", "front.csv.tmp.12x", "notes.txt.tmp.5", "front.csv",
                        ".spmopt-write-test.", ".spmopt-write-test.1a", "xfront.csv.tmp.1",
                        "study.sqlite.tmp.3", "front.csv.tmp.-1"})
    EXPECT_FALSE(is_tool_temporary(n)) << n;
}

TEST(HostileFiles, InputsAreComparedByFileIdentity) {
  const fs::path d = temp_dir();
  fs::create_directories(d / "o");
  std::ofstream(d / "o" / "front.json") << "{}";
  std::ofstream(d / "elsewhere.json") << "{}";
  fs::create_hard_link(d / "o" / "front.json", d / "hard.json");
  const auto refused = [&](const std::string& path) {
    try {
      check_inputs_outside_outputs((d / "o").string(), {{"config", path}});
    } catch (const std::runtime_error& e) {
      return std::string(e.what()).find("the config " + path + " is ") != std::string::npos;
    }
    return false;
  };
  EXPECT_TRUE(refused((d / "hard.json").string()));  // one inode, two names
  EXPECT_TRUE(refused((d / "o" / "front.json").string()));
  EXPECT_TRUE(refused((d / "o" / "." / "front.json").string()));
  EXPECT_TRUE(refused((d / "o" / "report.html").string()));  // not there yet: the name
  EXPECT_FALSE(refused((d / "elsewhere.json").string()));
  EXPECT_FALSE(refused((d / "o" / "notes.json").string()));
  EXPECT_NO_THROW(check_inputs_outside_outputs((d / "absent").string(), {{"config", "x"}}));
  fs::remove_all(d);
}

}  // namespace
}  // namespace spm::studies
