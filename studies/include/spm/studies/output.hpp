// Output helpers: atomic file writes (temporary name, then rename), the output folder (its
// files, leftover temporaries, inputs that must not be among them), and the numbers and counts
// of every output file and terminal line.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "spm/validation.hpp"

namespace spm::studies {

// The studies' number formats are one family, spm::format_number (%.*g in the C locale):
// fmt17 for files (it round-trips), fmtg for tables and terminal lines.

/// 17 significant digits (round-trips every double), "" for a non-finite value.
inline std::string fmt17(double v) { return std::isfinite(v) ? format_number(v, 17) : ""; }
/// fmt17 appended to `out` (nothing for a non-finite value), without a temporary string.
inline void append17(std::string& out, double v) {
  if (std::isfinite(v)) append_number(out, v, 17);
}
/// Compact form for tables: `digits` significant digits.
inline std::string fmtg(double v, int digits = 6) { return format_number(v, digits); }

/// The files a study writes into its output folder (besides the store): --force removes them, a
/// fresh run refuses a folder holding any of them.
inline constexpr const char* kStudyOutputs[] = {
    "report.html", "summary.json", "timeseries.csv", "sweep.csv",          "result.json",
    "history.csv", "front.csv",    "front.json",     "all_evaluations.csv"};

/// Every name a run writes, replaces or (--force) deletes in its output folder: kStudyOutputs,
/// the study store's files (study.sqlite and its -wal, -shm, -journal) and the folder lock.
const std::vector<std::string>& study_folder_files();

/// True for a temporary file of the tool's own naming: "<output>.tmp.<digits>" (an output of
/// kStudyOutputs) or ".spmopt-write-test.<digits>".
bool is_tool_temporary(const std::string& name);

/// Writes `content` to `path` through a new file `path.tmp.<pid>` (created with O_EXCL and
/// O_NOFOLLOW: it follows no symlink and reuses no file; the next free `path.tmp.<pid><n>` when
/// that name exists), fsync, a rename and an fsync of the folder, so that a reader never sees a
/// half-written file and an old file is replaced only by a complete new one. Throws
/// std::runtime_error naming the file and the reason (the temporary file then removed).
void write_file_atomic(const std::string& path, const std::string& content);

/// A file written in pieces, atomically: write_file_atomic's temporary file (O_EXCL,
/// O_NOFOLLOW), appended to through a buffer of kBufferBytes, and made `path` by commit() (fsync,
/// rename, fsync of the folder). Destroyed uncommitted, it removes its temporary file: a reader
/// never sees a half-written file under `path`, however long the file and however the run ends.
/// Not thread-safe. Throws std::runtime_error naming the file and the reason.
class AtomicFile {
 public:
  static constexpr std::size_t kBufferBytes = std::size_t{1} << 20;
  explicit AtomicFile(std::string path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  void write(std::string_view s);
  /// Flushes, syncs and renames the file to path(); afterwards nothing more can be written.
  void commit();
  const std::string& path() const { return path_; }
  std::uint64_t bytes() const { return bytes_; }  ///< written so far
 private:
  void drain();
  void put(const char* p, std::size_t n);  ///< writes n bytes from p, whatever the buffer holds
  [[noreturn]] void fail(const std::string& what, int err);
  std::string path_, tmp_, buf_;
  int fd_ = -1;
  std::uint64_t bytes_ = 0;
};
/// Bytes an unprivileged writer may still use on the file system of `dir` (statvfs); the
/// largest value when it cannot be told.
std::uint64_t free_disk_bytes(const std::string& dir);
/// The peak resident memory of this process since it started, bytes (/proc/self/status VmHWM:
/// its own, not its children's nor, after a fork and exec, its parent's); 0 when unknown.
std::uint64_t peak_memory_bytes();
/// "512 bytes", "3.4 MB", "2.1 GB" (powers of 1000).
std::string human_bytes(double bytes);
/// Creates `dir` (and parents) and checks that a file can be written in it (a new file that
/// follows no symlink, removed again). Throws std::runtime_error naming the folder and the reason.
void prepare_output_dir(const std::string& dir);

/// Removes the leftover temporary files (is_tool_temporary) in `dir` that a killed run left:
/// regular files and symlinks only, a symlink itself and never what it points to; no other file.
/// Throws std::runtime_error naming a file it cannot remove.
void remove_tool_temporaries(const std::string& dir);

/// An input file of a study: what it is ("config", "trajectory CSV") and its path.
struct StudyInput {
  std::string what, path;
};

/// Refuses (std::runtime_error naming the input and the output) an input that is, by file
/// identity (st_dev and st_ino, symlinks followed) or by its folder and name, one of the files a
/// run in `dir` writes, replaces or deletes: study_folder_files() and the leftover temporaries
/// there. Call it before anything in `dir` is written or deleted.
void check_inputs_outside_outputs(const std::string& dir, const std::vector<StudyInput>& inputs);

/// "1 start", "2 starts": a count and its noun, plural when the count is not 1.
std::string plural(std::size_t n, const std::string& noun);

}  // namespace spm::studies
