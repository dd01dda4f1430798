#include "spm/studies/csv_trajectory.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "input_file.hpp"
#include "spm/studies/config.hpp"
#include "spm/trajectory.hpp"
#include "spm/validation.hpp"

namespace spm::studies {

namespace fs = std::filesystem;

CsvError::CsvError(const std::string& file, std::size_t line, const std::string& msg)
    : std::runtime_error((line ? file + ":" + std::to_string(line) : file) + ": " + msg),
      file_(file),
      msg_(msg),
      line_(line) {}

std::string CsvError::where() const { return line_ ? file_ + ":" + std::to_string(line_) : file_; }

namespace {
std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream is(line);
  while (std::getline(is, cell, ',')) {
    const auto b = cell.find_first_not_of(" \t\r");
    const auto e = cell.find_last_not_of(" \t\r");
    out.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}
bool blank(const std::string& line) { return line.find_first_not_of(" \t\r") == std::string::npos; }

/// "the file does not exist", with the most similar regular file's name in the same folder.
std::string missing_file_message(const fs::path& p) {
  fs::path dir = p.parent_path();
  if (dir.empty()) dir = ".";
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    return "the file does not exist (nor does its folder " + dir.string() + ")";
  constexpr std::size_t kMaxNames = 10000;  // enough for any trajectory folder, bounded time
  std::vector<std::string> names;
  for (auto it = fs::directory_iterator(dir, fs::directory_options::skip_permission_denied, ec);
       !ec && it != fs::directory_iterator() && names.size() < kMaxNames; it.increment(ec)) {
    std::error_code ec2;
    if (it->is_regular_file(ec2)) names.push_back(it->path().filename().string());
  }
  std::sort(names.begin(), names.end());  // the same hint whatever the directory order
  const std::string hint = did_you_mean(p.filename().string(), names);
  return "the file does not exist" +
         (hint.empty() ? std::string() : "; did you mean " + hint + "?");
}

/// A CSV file open for reading: throws CsvError (line 0) unless `path` is a regular file of at
/// most input::kMaxCsvBytes that opens (a FIFO or a device is refused before any read).
class CsvInput {
 public:
  explicit CsvInput(const std::string& path)
      : file_(path, input::kMaxCsvBytes, "the CSV file"), buf_(file_.fd()), in_(&buf_) {
    if (file_.ok()) return;
    std::error_code ec;
    if (fs::status(path, ec).type() == fs::file_type::not_found)
      throw CsvError(path, 0, missing_file_message(path));
    throw CsvError(path, 0, file_.error());
  }
  std::istream& stream() { return in_; }

 private:
  input::RegularFile file_;
  input::FdStreambuf buf_;
  std::istream in_;
};

/// Reads the next line of `in` into `line` (without its '\n'); false at the end. Reads at most
/// kMaxCsvLineBytes + 1 bytes of a line (a longer one is a CsvError at `lineno`) and counts what
/// it read into `total` (more than kMaxCsvBytes is a CsvError): an endless input stops there.
bool next_line(std::istream& in, std::string& line, std::vector<char>& buf, std::uint64_t& total,
               const std::string& path, std::size_t lineno) {
  buf.resize(input::kMaxCsvLineBytes + 1);
  in.getline(buf.data(), static_cast<std::streamsize>(buf.size()));
  const auto n = static_cast<std::size_t>(in.gcount());
  if (in.fail() && !in.eof() && n == input::kMaxCsvLineBytes)
    throw CsvError(path, lineno,
                   "the line is longer than " + std::to_string(input::kMaxCsvLineBytes) +
                       " bytes, the limit for one line");
  if (in.fail()) return false;  // the end (or a read error: what was read is checked as usual)
  total += n;
  if (total > input::kMaxCsvBytes)
    throw CsvError(path, lineno,
                   "the file is larger than the limit of " + input::size_text(input::kMaxCsvBytes));
  line.assign(buf.data(), in.eof() ? n : n - 1);  // n counts the '\n' read, unless at the end
  return true;
}

/// A cell as a message quotes it: at most 60 bytes.
std::string quote_cell(const std::string& s) { return input::truncated(s, 60); }

/// The named columns of a CSV file, names[0] being the time (strictly increasing) when `time`.
using Table = CsvColumns;

Table read_table(std::istream& in, const std::string& path, const std::vector<std::string>& names,
                 std::size_t min_rows, bool time = true) {
  const std::size_t nn = names.size();
  std::string expected;
  for (std::size_t k = 0; k < nn; ++k) expected += (k ? "," : "") + names[k];
  std::vector<int> col(nn, -1);
  std::size_t ncols = 0;
  std::string line;
  std::size_t lineno = 0;
  bool header = false;
  Table out;
  out.cols.resize(nn);
  std::vector<double> v(nn);
  std::vector<char> buf;
  std::uint64_t total = 0;
  while (next_line(in, line, buf, total, path, lineno + 1)) {
    ++lineno;
    if (lineno == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0)
      line.erase(0, 3);  // UTF-8 byte-order mark
    if (blank(line)) continue;
    if (line.front() == '#') {
      const auto b = line.find_first_not_of(" \t", 1);
      const auto e = line.find_last_not_of(" \t\r");
      out.comments.push_back(b == std::string::npos ? "" : line.substr(b, e - b + 1));
      continue;
    }
    const auto cells = split(line);
    if (!header) {
      ncols = cells.size();
      for (std::size_t c = 0; c < cells.size(); ++c)
        for (std::size_t k = 0; k < nn; ++k)
          if (cells[c] == names[k]) {
            if (col[k] >= 0)
              throw CsvError(path, lineno, "column '" + quote_cell(cells[c]) + "' appears twice");
            col[k] = static_cast<int>(c);
          }
      std::string missing;
      for (std::size_t k = 0; k < nn; ++k)
        if (col[k] < 0) missing += std::string(missing.empty() ? "" : ", ") + names[k];
      if (!missing.empty())
        throw CsvError(path, lineno,
                       "missing column(s) " + missing + "; the header must name " + expected);
      header = true;
      continue;
    }
    if (cells.size() != ncols)
      throw CsvError(
          path, lineno,
          "expected " + std::to_string(ncols) + " fields, got " + std::to_string(cells.size()));
    for (std::size_t k = 0; k < nn; ++k) {
      const std::string& s = cells[static_cast<std::size_t>(col[k])];
      const char* b = s.data();
      const char* e = s.data() + s.size();
      auto [p, ec] = std::from_chars(b, e, v[k]);
      if (ec != std::errc() || p != e || s.empty())
        throw CsvError(path, lineno, names[k] + " = '" + quote_cell(s) + "' is not a number");
      if (!std::isfinite(v[k]))
        throw CsvError(path, lineno, names[k] + " = " + quote_cell(s) + " is not finite");
    }
    if (time && !out.cols[0].empty() && !(v[0] > out.cols[0].back()))
      throw CsvError(path, lineno,
                     names[0] + " = " + format_number(v[0], 17) +
                         " is not greater than the previous " + names[0] + " = " +
                         format_number(out.cols[0].back(), 17) + " (time must increase strictly)");
    for (std::size_t k = 0; k < nn; ++k) out.cols[k].push_back(v[k]);
    out.lines.push_back(lineno);
  }
  if (!header) throw CsvError(path, lineno, "no header row (expected " + expected + ")");
  if (out.lines.size() < min_rows)
    throw CsvError(path, lineno,
                   "need at least " + std::to_string(min_rows) + " data rows, got " +
                       std::to_string(out.lines.size()));
  return out;
}
}  // namespace

CsvColumns read_csv_columns(const std::string& path, const std::vector<std::string>& names,
                            std::size_t min_rows) {
  CsvInput in(path);
  return read_table(in.stream(), path, names, min_rows, false);
}

EulerSamples read_euler_csv(const std::string& path) {
  CsvInput in(path);
  return read_euler_csv(in.stream(), path);
}

EulerSamples read_euler_csv(std::istream& in, const std::string& path) {
  Table tab = read_table(in, path, {"t_s", "psi_rad", "phi_rad", "delta_rad"}, 2);
  EulerSamples out;
  out.t = std::move(tab.cols[0]);
  for (std::size_t k = 0; k < 3; ++k) out.x[k] = std::move(tab.cols[k + 1]);
  return out;
}

QuaternionSamples read_quaternion_csv(const std::string& path) {
  CsvInput in(path);
  return read_quaternion_csv(in.stream(), path);
}

QuaternionSamples read_quaternion_csv(std::istream& in, const std::string& path) {
  Table tab = read_table(in, path, {"t_s", "qw", "qx", "qy", "qz"}, 3);
  QuaternionSamples out;
  out.t = std::move(tab.cols[0]);
  for (std::size_t k = 0; k < 4; ++k) out.q[k] = std::move(tab.cols[k + 1]);
  // The trajectory's own checks (unit norm, steps of at most 90 deg, the spline's spacing),
  // reported at the line of the sample they name.
  try {
    const QuaternionTrajectory check(out.t, out.q);
  } catch (const TrajectorySampleError& e) {
    const std::size_t k = std::min(e.sample(), tab.lines.size() - 1);
    throw CsvError(path, tab.lines[k], e.message());
  }
  return out;
}

std::string milliseconds_warning(const std::vector<double>& t) {
  if (t.size() < 2) return "";
  std::vector<double> steps(t.size() - 1);
  bool integers = std::floor(t[0]) == t[0];
  for (std::size_t k = 0; k + 1 < t.size(); ++k) {
    steps[k] = t[k + 1] - t[k];
    integers = integers && std::floor(t[k + 1]) == t[k + 1];
  }
  std::sort(steps.begin(), steps.end());
  const std::size_t m = steps.size() / 2;
  const double median = steps.size() % 2 ? steps[m] : 0.5 * (steps[m - 1] + steps[m]);
  const double span = t.back() - t.front();
  if (!((median >= 1 && span > 100) || (integers && steps.front() >= 1 && span > 60))) return "";
  return "the times look like milliseconds (median step " + format_number(median, 6) + ", span " +
         format_number(span, 6) + (integers ? ", every time an integer" : "") +
         "): t_s must be in seconds";
}

}  // namespace spm::studies
