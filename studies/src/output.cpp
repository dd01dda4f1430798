#include "spm/studies/output.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <system_error>
#include <utility>

namespace spm::studies {

namespace fs = std::filesystem;

namespace {

constexpr const char* kWriteTest = ".spmopt-write-test.";
/// How many names write_file_atomic and prepare_output_dir try before giving up.
constexpr int kNameAttempts = 100;

/// "PATH: REASON" for the errno `err`.
std::string failure(const std::string& what, const std::string& path, int err) {
  return what + " " + path + ": " + std::strerror(err);
}

/// Creates `stem` + "<pid>" (then "<pid><n>" while that exists) as a new file that follows no
/// symlink and reuses no file; returns its descriptor and sets `name`. Throws naming the path.
int create_exclusive(const std::string& stem, std::string& name) {
  const std::string pid = std::to_string(::getpid());
  for (int n = 0; n < kNameAttempts; ++n) {
    name = stem + pid + (n == 0 ? "" : std::to_string(n));
    const int fd = ::open(name.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
    if (fd >= 0) return fd;
    if (errno != EEXIST) throw std::runtime_error(failure("cannot create", name, errno));
  }
  throw std::runtime_error("cannot create a temporary file " + stem + pid +
                           ": that name and the next ones exist (remove the leftovers)");
}

/// fsync of the folder `dir` (a rename in it made durable); throws naming it. File systems that
/// cannot sync a folder (EINVAL, ENOTSUP) are let be.
void sync_dir(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error(failure("cannot open folder", dir, errno));
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0 && err != EINVAL && err != ENOTSUP)
    throw std::runtime_error(failure("cannot sync folder", dir, err));
}

/// True for "<digits>" (one or more).
bool all_digits(const std::string& s) {
  if (s.empty()) return false;
  for (char c : s)
    if (c < '0' || c > '9') return false;
  return true;
}

/// st_dev and st_ino of `path` (following symlinks when `follow`); false if it is not there.
bool identity(const std::string& path, bool follow, dev_t& dev, ino_t& ino) {
  struct stat st {};
  if ((follow ? ::stat(path.c_str(), &st) : ::lstat(path.c_str(), &st)) != 0) return false;
  dev = st.st_dev;
  ino = st.st_ino;
  return true;
}

/// True when `a` and `b` exist and are one file (st_dev and st_ino, symlinks followed).
bool same_file(const std::string& a, const std::string& b) {
  dev_t da{}, db{};
  ino_t ia{}, ib{};
  return identity(a, true, da, ia) && identity(b, true, db, ib) && da == db && ia == ib;
}

/// True when `input` names the entry `name` of the folder `dir` (its own folder is `dir` by
/// identity and its file name is `name`), whatever that entry is or whether it exists.
bool names_entry(const fs::path& input, const std::string& dir, const std::string& name) {
  if (input.filename() != name) return false;
  const fs::path parent = input.parent_path().empty() ? fs::path(".") : input.parent_path();
  return same_file(parent.string(), dir);
}

}  // namespace

const std::vector<std::string>& study_folder_files() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> v(std::begin(kStudyOutputs), std::end(kStudyOutputs));
    for (const char* f : {"study.sqlite", "study.sqlite-wal", "study.sqlite-shm",
                          "study.sqlite-journal", ".spmopt.lock"})
      v.push_back(f);
    return v;
  }();
  return names;
}

bool is_tool_temporary(const std::string& name) {
  if (name.rfind(kWriteTest, 0) == 0) return all_digits(name.substr(std::strlen(kWriteTest)));
  for (const char* out : kStudyOutputs) {
    const std::string stem = std::string(out) + ".tmp.";
    if (name.rfind(stem, 0) == 0) return all_digits(name.substr(stem.size()));
  }
  return false;
}

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
  fd_ = create_exclusive(path_ + ".tmp.", tmp_);
  buf_.reserve(kBufferBytes);
}

AtomicFile::~AtomicFile() {
  if (fd_ >= 0) {
    ::close(fd_);
    ::unlink(tmp_.c_str());
  }
}

void AtomicFile::fail(const std::string& what, int err) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  ::unlink(tmp_.c_str());
  throw std::runtime_error(failure(what, tmp_, err));
}

void AtomicFile::put(const char* p, std::size_t left) {
  while (left > 0) {
    const ssize_t n = ::write(fd_, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("cannot write", errno);
    }
    p += n;
    left -= static_cast<std::size_t>(n);
  }
}

void AtomicFile::drain() {
  put(buf_.data(), buf_.size());
  buf_.clear();
}

void AtomicFile::write(std::string_view s) {
  if (fd_ < 0) throw std::logic_error("AtomicFile::write after commit or failure: " + path_);
  bytes_ += s.size();
  if (buf_.size() + s.size() > kBufferBytes) {
    drain();
    if (s.size() > kBufferBytes) {  // a large piece goes straight through, not via the buffer
      put(s.data(), s.size());
      return;
    }
  }
  buf_.append(s);
}

void AtomicFile::commit() {
  if (fd_ < 0) throw std::logic_error("AtomicFile::commit twice or after a failure: " + path_);
  drain();
  if (::fsync(fd_) != 0) fail("cannot sync", errno);
  const int rc = ::close(fd_);
  fd_ = -1;
  if (rc != 0) {
    const int err = errno;
    ::unlink(tmp_.c_str());
    throw std::runtime_error(failure("cannot close", tmp_, err));
  }
  if (::rename(tmp_.c_str(), path_.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp_.c_str());
    throw std::runtime_error("cannot rename " + tmp_ + " to " + path_ + ": " + std::strerror(err));
  }
  const fs::path parent = fs::path(path_).parent_path();
  sync_dir(parent.empty() ? "." : parent.string());
}

void write_file_atomic(const std::string& path, const std::string& content) {
  AtomicFile f(path);
  f.write(content);
  f.commit();
}

std::uint64_t free_disk_bytes(const std::string& dir) {
  struct statvfs st {};
  if (::statvfs(dir.c_str(), &st) != 0) return std::numeric_limits<std::uint64_t>::max();
  return static_cast<std::uint64_t>(st.f_bavail) * static_cast<std::uint64_t>(st.f_frsize);
}

std::uint64_t peak_memory_bytes() {
  std::FILE* f = std::fopen("/proc/self/status", "re");
  if (!f) return 0;
  char line[256];
  std::uint64_t kb = 0;
  while (std::fgets(line, sizeof line, f))
    if (std::strncmp(line, "VmHWM:", 6) == 0) {
      kb = std::strtoull(line + 6, nullptr, 10);
      break;
    }
  std::fclose(f);
  return kb * 1024;
}

std::string human_bytes(double bytes) {
  if (bytes < 1000) return std::to_string(static_cast<long long>(bytes)) + " bytes";
  const char* units[] = {"kB", "MB", "GB", "TB", "PB", "EB"};
  int u = -1;
  while (bytes >= 1000 && u < 5) {
    bytes /= 1000;
    ++u;
  }
  char b[32];
  std::snprintf(b, sizeof b, "%.3g %s", bytes, units[u]);
  return b;
}

void prepare_output_dir(const std::string& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw std::runtime_error("output folder " + dir + " exists and is not a folder");
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("cannot create output folder " + dir + ": " + ec.message());
  std::string probe;
  int fd = -1;
  try {
    fd = create_exclusive((fs::path(dir) / kWriteTest).string(), probe);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error("output folder " + dir + " is not writable (" + e.what() + ")");
  }
  ::close(fd);
  ::unlink(probe.c_str());
}

void remove_tool_temporaries(const std::string& dir) {
  std::error_code ec;
  fs::directory_iterator it(dir, ec);
  if (ec) throw std::runtime_error("cannot list output folder " + dir + ": " + ec.message());
  std::vector<fs::path> doomed;
  for (const auto& e : it) {
    if (!is_tool_temporary(e.path().filename().string())) continue;
    const fs::file_type t = e.symlink_status(ec).type();  // the entry itself, not its target
    if (!ec && (t == fs::file_type::regular || t == fs::file_type::symlink))
      doomed.push_back(e.path());
  }
  for (const auto& p : doomed)  // unlink: a symlink goes, what it points to stays
    if (::unlink(p.c_str()) != 0 && errno != ENOENT)
      throw std::runtime_error(
          failure("cannot remove the leftover temporary file", p.string(), errno));
}

void check_inputs_outside_outputs(const std::string& dir, const std::vector<StudyInput>& inputs) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return;  // created later: it holds none of them
  struct Candidate {
    std::string name, role;
  };
  std::vector<Candidate> cands;
  for (const auto& f : study_folder_files())
    cands.push_back({f, f.rfind("study.sqlite", 0) == 0 || f == ".spmopt.lock"
                            ? "a file of the study store, which --force deletes"
                            : "an output the run writes, replacing the file there (--force "
                              "deletes it first)"});
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string name = e.path().filename().string();
    if (is_tool_temporary(name))
      cands.push_back({name, "a leftover temporary file, which --resume and --force delete"});
  }
  for (const auto& in : inputs) {
    const fs::path ip(in.path);
    for (const auto& c : cands) {
      const std::string cp = (fs::path(dir) / c.name).string();
      if (names_entry(ip, dir, c.name) || same_file(in.path, cp))
        throw std::runtime_error("the " + in.what + " " + in.path + " is " + cp + ", " + c.role +
                                 "; move the " + in.what +
                                 " out of the output folder or choose another --out");
    }
  }
}

std::string plural(std::size_t n, const std::string& noun) {
  return std::to_string(n) + " " + noun + (n == 1 ? "" : "s");
}

}  // namespace spm::studies
