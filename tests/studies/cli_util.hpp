// Shared by the end-to-end tests: running the spmopt binary, temporary folders, reading files.
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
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

/// The environment with `set` replacing or adding variables.
inline std::vector<std::string> environment(const std::map<std::string, std::string>& set) {
  std::vector<std::string> env;
  for (char** e = environ; *e; ++e) {
    const std::string kv = *e;
    const auto eq = kv.find('=');
    if (eq != std::string::npos && set.count(kv.substr(0, eq))) continue;
    env.push_back(kv);
  }
  for (const auto& [k, v] : set) env.push_back(k + "=" + v);
  return env;
}

/// spmopt started in the background, to be signalled: stdout to `out_fd` (or `log`), stderr to
/// `log`, the environment changed by `env`, SIGPIPE at its default (as from a shell), optionally in
/// its own process group (as a terminal's foreground job: a Ctrl-C goes to the whole group).
class SpmoptProcess {
 public:
  SpmoptProcess(const std::vector<std::string>& args, const fs::path& log,
                const std::map<std::string, std::string>& env = {}, int out_fd = -1,
                bool own_group = false) {
    std::vector<std::string> a = {SPM_SPMOPT};
    a.insert(a.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (auto& s : a) argv.push_back(s.data());
    argv.push_back(nullptr);
    std::vector<std::string> e = environment(env);
    std::vector<char*> envp;
    for (auto& s : e) envp.push_back(s.data());
    envp.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 2, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (out_fd >= 0)
      posix_spawn_file_actions_adddup2(&fa, out_fd, 1);
    else
      posix_spawn_file_actions_adddup2(&fa, 2, 1);
    posix_spawnattr_t at;
    posix_spawnattr_init(&at);
    sigset_t def;
    sigemptyset(&def);
    sigaddset(&def, SIGPIPE);
    sigaddset(&def, SIGINT);
    sigaddset(&def, SIGTERM);
    posix_spawnattr_setsigdefault(&at, &def);
    short flags = POSIX_SPAWN_SETSIGDEF;
    if (own_group) {
      posix_spawnattr_setpgroup(&at, 0);
      flags |= POSIX_SPAWN_SETPGROUP;
    }
    posix_spawnattr_setflags(&at, flags);
    if (posix_spawn(&pid_, argv[0], &fa, &at, argv.data(), envp.data()) != 0)
      throw std::runtime_error("posix_spawn");
    posix_spawn_file_actions_destroy(&fa);
    posix_spawnattr_destroy(&at);
  }
  ~SpmoptProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      wait();
    }
  }
  pid_t pid() const { return pid_; }
  void signal(int sig) const { ::kill(pid_, sig); }
  /// Waits for the end: the exit code, or -(signal) when a signal ended it; `usage`, when given,
  /// gets the process's resource usage (ru_maxrss: its peak resident memory, kB).
  int wait(struct rusage* usage = nullptr) {
    int st = 0;
    struct rusage ru {};
    ::wait4(pid_, &st, 0, &ru);
    if (usage) *usage = ru;
    pid_ = -1;
    return WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
  }

 private:
  pid_t pid_ = -1;
};

}  // namespace spm::test
