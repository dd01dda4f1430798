// Reading the user's input files under hostile conditions (issue 16): size caps, only regular
// files (a FIFO or /dev/zero is refused before any read, so nothing blocks or reads forever),
// paths that must be UTF-8 (they are written into the result files' JSON) and messages that
// print what the user gave with its control and invalid bytes escaped. Header-only, internal to
// the studies library and the spmopt command.
#pragma once

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <streambuf>
#include <string>
#include <string_view>

namespace spm::studies::input {

/// The largest config file read (real configs are a few KiB).
inline constexpr std::uint64_t kMaxConfigBytes = std::uint64_t{16} << 20;
/// The largest trajectory CSV file read: 10,000,000 samples (the grid's limit) at ~100 bytes.
inline constexpr std::uint64_t kMaxCsvBytes = std::uint64_t{1} << 30;
/// The longest line of a trajectory CSV file, without its line end.
inline constexpr std::size_t kMaxCsvLineBytes = std::size_t{64} << 10;

/// Whether `s` is well-formed UTF-8 (no overlong forms, surrogates or code points > U+10FFFF).
inline bool valid_utf8(std::string_view s) {
  std::size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    std::size_t n = 0;
    std::uint32_t cp = 0;
    if (c < 0x80) {
      ++i;
      continue;
    } else if (c >= 0xC2 && c <= 0xDF) {
      n = 1;
      cp = c & 0x1Fu;
    } else if (c >= 0xE0 && c <= 0xEF) {
      n = 2;
      cp = c & 0x0Fu;
    } else if (c >= 0xF0 && c <= 0xF4) {
      n = 3;
      cp = c & 0x07u;
    } else {
      return false;
    }
    for (std::size_t k = 1; k <= n; ++k) {
      if (i + k >= s.size()) return false;
      const auto d = static_cast<unsigned char>(s[i + k]);
      if ((d & 0xC0u) != 0x80u) return false;
      cp = (cp << 6) | (d & 0x3Fu);
    }
    if ((n == 2 && cp < 0x800) || (n == 3 && cp < 0x10000) || cp > 0x10FFFF ||
        (cp >= 0xD800 && cp <= 0xDFFF))
      return false;
    i += n + 1;
  }
  return true;
}

/// `s` for a terminal message: control bytes as \n, \t, \r or \xHH, DEL and every byte that is
/// not part of well-formed UTF-8 as \xHH; everything else as is.
inline std::string printable(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  auto hex = [&](unsigned char c) {
    char b[5];
    std::snprintf(b, sizeof b, "\\x%02x", c);
    out += b;
  };
  std::size_t i = 0;
  while (i < s.size()) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c >= 0x80) {
      // the longest well-formed sequence starting here, else this one byte escaped
      std::size_t n = c >= 0xF0 ? 4 : c >= 0xE0 ? 3 : c >= 0xC0 ? 2 : 1;
      if (n > 1 && i + n <= s.size() && valid_utf8(s.substr(i, n))) {
        out.append(s.substr(i, n));
        i += n;
      } else {
        hex(c);
        ++i;
      }
      continue;
    }
    if (c == '\n')
      out += "\\n";
    else if (c == '\t')
      out += "\\t";
    else if (c == '\r')
      out += "\\r";
    else if (c < 0x20 || c == 0x7F)
      hex(c);
    else
      out += static_cast<char>(c);
    ++i;
  }
  return out;
}

/// `s` cut to `limit` bytes (at a character boundary), "..." marking the cut.
inline std::string truncated(std::string_view s, std::size_t limit = 60) {
  if (s.size() <= limit) return std::string(s);
  std::size_t n = limit - 3;
  while (n > 0 && (static_cast<unsigned char>(s[n]) & 0xC0u) == 0x80u) --n;
  return std::string(s.substr(0, n)) + "...";
}

/// "16 MiB" for a power-of-two byte count of whole MiB or GiB, else "N bytes".
inline std::string size_text(std::uint64_t bytes) {
  if (bytes >= (std::uint64_t{1} << 30) && bytes % (std::uint64_t{1} << 30) == 0)
    return std::to_string(bytes >> 30) + " GiB";
  if (bytes >= (std::uint64_t{1} << 20) && bytes % (std::uint64_t{1} << 20) == 0)
    return std::to_string(bytes >> 20) + " MiB";
  if (bytes >= 1024 && bytes % 1024 == 0) return std::to_string(bytes >> 10) + " KiB";
  return std::to_string(bytes) + " bytes";
}

/// A file opened for reading: its descriptor (closed with it) or, when it was refused, why.
class RegularFile {
 public:
  /// Opens `path` without blocking (a FIFO with no writer), then refuses it unless it is a
  /// regular file of at most `cap` bytes; `what` names it in the message ("the config file").
  RegularFile(const std::string& path, std::uint64_t cap, const char* what) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
    if (fd_ < 0) {
      error_ = errno == ENOENT ? "the file does not exist"
                               : std::string("cannot open the file: ") + std::strerror(errno);
      return;
    }
    struct stat st {};
    if (::fstat(fd_, &st) != 0) {
      error_ = std::string("cannot read the file: ") + std::strerror(errno);
    } else if (!S_ISREG(st.st_mode)) {
      const char* kind = S_ISDIR(st.st_mode)    ? "a directory"
                         : S_ISFIFO(st.st_mode) ? "a FIFO"
                         : S_ISCHR(st.st_mode)  ? "a character device"
                         : S_ISBLK(st.st_mode)  ? "a block device"
                         : S_ISSOCK(st.st_mode) ? "a socket"
                                                : "not a regular file";
      error_ = std::string("not a regular file (") + kind + "): " + what + " must be a file";
    } else if (static_cast<std::uint64_t>(st.st_size) > cap) {
      error_ = std::string(what) + " is " + std::to_string(st.st_size) + " bytes; the limit is " +
               size_text(cap);
    } else {
      // a regular file: reads never block, the flag only mattered for the open
      ::fcntl(fd_, F_SETFL, ::fcntl(fd_, F_GETFL) & ~O_NONBLOCK);
      return;
    }
    ::close(fd_);
    fd_ = -1;
  }
  RegularFile(const RegularFile&) = delete;
  RegularFile& operator=(const RegularFile&) = delete;
  ~RegularFile() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool ok() const { return fd_ >= 0; }
  const std::string& error() const { return error_; }
  int fd() const { return fd_; }

  /// Reads up to `max` bytes into `out` (appending); false on a read error (errno set).
  bool read_up_to(std::string& out, std::uint64_t max) const {
    char buf[1 << 16];
    while (out.size() < max) {
      const std::size_t want =
          static_cast<std::size_t>(std::min<std::uint64_t>(sizeof buf, max - out.size()));
      const ssize_t n = ::read(fd_, buf, want);
      if (n < 0 && errno == EINTR) continue;
      if (n < 0) return false;
      if (n == 0) break;
      out.append(buf, static_cast<std::size_t>(n));
    }
    return true;
  }

 private:
  int fd_ = -1;
  std::string error_;
};

/// A read-only stream buffer over a RegularFile's descriptor.
class FdStreambuf : public std::streambuf {
 public:
  explicit FdStreambuf(int fd) : fd_(fd) {}

 protected:
  int_type underflow() override {
    if (gptr() < egptr()) return traits_type::to_int_type(*gptr());
    ssize_t n;
    do n = ::read(fd_, buf_, sizeof buf_);
    while (n < 0 && errno == EINTR);
    if (n <= 0) return traits_type::eof();
    setg(buf_, buf_, buf_ + n);
    return traits_type::to_int_type(*gptr());
  }

 private:
  int fd_;
  char buf_[1 << 16];
};

}  // namespace spm::studies::input
