// Shared by the end-to-end tests: running the spmopt binary, temporary folders, reading files.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace spm::test {

namespace fs = std::filesystem;

struct Result {
  int rc;
  std::string out, err;
};

inline std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

inline fs::path temp_dir() {
  std::string t = (fs::temp_directory_path() / "spmopt-test-XXXXXX").string();
  if (!::mkdtemp(t.data())) throw std::runtime_error("mkdtemp");
  return t;
}

/// Runs `spmopt ARGS` through the shell; its exit code (-1 if it did not exit) and output.
inline Result spmopt(const std::string& args) {
  const fs::path d = temp_dir();
  const std::string cmd = std::string(SPM_SPMOPT) + " " + args + " > " + (d / "out").string() +
                          " 2> " + (d / "err").string();
  const int st = std::system(cmd.c_str());
  Result r{WIFEXITED(st) ? WEXITSTATUS(st) : -1, slurp(d / "out"), slurp(d / "err")};
  fs::remove_all(d);
  return r;
}

/// spmopt started in the background (stdout and stderr to `log`), to be signalled.
class SpmoptProcess {
 public:
  SpmoptProcess(const std::vector<std::string>& args, const fs::path& log) {
    std::vector<std::string> a = {SPM_SPMOPT};
    a.insert(a.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& s : a) argv.push_back(s.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    if (posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ) != 0)
      throw std::runtime_error("posix_spawn");
    posix_spawn_file_actions_destroy(&fa);
  }
  ~SpmoptProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      wait();
    }
  }
  void signal(int sig) const { ::kill(pid_, sig); }
  /// Waits for the end: the exit code, or -(signal) when a signal ended it.
  int wait() {
    int st = 0;
    ::waitpid(pid_, &st, 0);
    pid_ = -1;
    return WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
  }

 private:
  pid_t pid_ = -1;
};

}  // namespace spm::test
