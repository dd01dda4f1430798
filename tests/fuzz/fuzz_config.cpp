// libFuzzer target over config parsing and validation: the input is a config file's text,
// taken through parse_config_text, the code path load_config takes (JSON with duplicate-key
// detection, then validation). ConfigError is the expected outcome of bad input; any other
// exception, a crash, a hang or a sanitizer report is a finding. Nothing is written and no
// study runs. The seeds: corpus/config, then tests/data/bad and configs/ (seed_dirs.hpp).
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "seed_dirs.hpp"
#include "spm/studies/config.hpp"

extern "C" int LLVMFuzzerInitialize(int* argc, char*** argv) {
  spm::fuzz::add_seed_dirs(argc, argv);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  // A csv trajectory's file is read: relative names resolve against tests/data/bad, as
  // load_config resolves them for the bad configs there, so their CSV files are found (and
  // "../paper_trajectory_coarse.csv" is a valid trajectory). Paths into /proc, /sys or /dev are
  // skipped (an endless pseudo-file such as /proc/kcore would be a hang of the harness, not of the
  // parser), and so are escaped slashes, which could spell them.
  for (const char* s : {"/proc", "/sys", "/dev", "\\/", "\\u002f", "\\u002F"})
    if (text.find(s) != std::string::npos) return -1;  // not added to the corpus
  try {
    const spm::studies::StudyConfig cfg =
        spm::studies::parse_config_text(text, "fuzz.json", SPM_FUZZ_BASE_DIR);
    (void)cfg.resolved.dump();  // the resolved config must serialize
  } catch (const spm::studies::ConfigError& e) {
    if (e.issues().empty()) {
      std::fprintf(stderr, "ConfigError without issues: %s\n", e.what());
      std::abort();
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "unexpected exception (not ConfigError): %s\n", e.what());
    std::abort();
  }
  return 0;
}
