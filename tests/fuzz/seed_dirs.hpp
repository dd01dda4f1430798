// The fuzz targets' extra seed directories: the repository's own inputs (tests/data/bad,
// configs/, tests/data), read where they are instead of copied into tests/fuzz/corpus, which
// holds only the seeds they do not already cover.
//
// SPM_FUZZ_SEED_DIRS (tests/fuzz/CMakeLists.txt) lists them, separated by ':' as in PATH.
// libFuzzer calls LLVMFuzzerInitialize before it reads its command line, so a fuzzing run
// given a corpus directory (./test.sh: `fuzz_X NEW_DIR tests/fuzz/corpus/X`, or the replay
// ctest with -runs=0) also reads the seed directories: libFuzzer writes new inputs only to
// the first directory, so they stay read only. Runs over files only (reproducing a crash)
// and the corpus-editing modes (-merge, -set_cover_merge, -minimize_crash, -cleanse_crash)
// get no extra inputs, nor does any run with SPM_FUZZ_NO_SEED_DIRS=1 in its environment.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

namespace spm::fuzz {

inline void add_seed_dirs(int* argc, char*** argv) {
  namespace fs = std::filesystem;
  if (const char* off = std::getenv("SPM_FUZZ_NO_SEED_DIRS"); off && std::string_view(off) == "1")
    return;
  bool fuzzing = false;
  std::vector<fs::path> given;
  for (int i = 1; i < *argc; ++i) {
    const std::string_view a((*argv)[i]);
    for (const std::string_view mode :
         {"-merge=", "-set_cover_merge=", "-minimize_crash=", "-cleanse_crash="})
      if (a.starts_with(mode) && a.substr(mode.size()) != "0") return;
    if (a.starts_with("-")) continue;
    std::error_code ec;
    if (fs::is_directory(a, ec)) fuzzing = true;
    given.emplace_back(a);
  }
  if (!fuzzing) return;

  static std::vector<std::string> extra;
  const std::string_view list = SPM_FUZZ_SEED_DIRS;
  for (std::size_t b = 0; b <= list.size();) {
    std::size_t e = list.find(':', b);
    if (e == std::string_view::npos) e = list.size();
    const fs::path dir(list.substr(b, e - b));
    b = e + 1;
    bool present = dir.empty();
    for (const fs::path& g : given) {
      std::error_code ec;
      present = present || fs::equivalent(g, dir, ec);
    }
    if (!present) extra.push_back(dir.string());
  }
  if (extra.empty()) return;

  static std::vector<char*> args;
  args.assign(*argv, *argv + *argc);
  for (std::string& s : extra) args.push_back(s.data());
  *argc = static_cast<int>(args.size());
  args.push_back(nullptr);
  *argv = args.data();
}

}  // namespace spm::fuzz
