#include "spm/studies/csv_trajectory.hpp"

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace spm::studies {

CsvError::CsvError(const std::string& file, std::size_t line, const std::string& msg)
    : std::runtime_error(file + ":" + std::to_string(line) + ": " + msg),
      file_(file),
      msg_(msg),
      line_(line) {}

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
}  // namespace

EulerSamples read_euler_csv(const std::string& path) {
  std::error_code fs_ec;
  if (std::filesystem::exists(path, fs_ec) && !std::filesystem::is_regular_file(path, fs_ec))
    throw CsvError(path, 0, "not a regular file");
  std::ifstream in(path);
  if (!in) throw CsvError(path, 0, "cannot open the file");
  return read_euler_csv(in, path);
}

EulerSamples read_euler_csv(std::istream& in, const std::string& path) {
  const char* names[4] = {"t_s", "psi_rad", "phi_rad", "delta_rad"};
  int col[4] = {-1, -1, -1, -1};
  std::size_t ncols = 0;
  std::string line;
  std::size_t lineno = 0;
  bool header = false;
  EulerSamples out;
  while (std::getline(in, line)) {
    ++lineno;
    if (lineno == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0)
      line.erase(0, 3);  // UTF-8 byte-order mark
    if (blank(line) || line.front() == '#') continue;
    const auto cells = split(line);
    if (!header) {
      ncols = cells.size();
      for (std::size_t c = 0; c < cells.size(); ++c)
        for (int k = 0; k < 4; ++k)
          if (cells[c] == names[k]) {
            if (col[k] >= 0)
              throw CsvError(path, lineno, "column '" + cells[c] + "' appears twice");
            col[k] = static_cast<int>(c);
          }
      std::string missing;
      for (int k = 0; k < 4; ++k)
        if (col[k] < 0) missing += std::string(missing.empty() ? "" : ", ") + names[k];
      if (!missing.empty())
        throw CsvError(path, lineno,
                       "missing column(s) " + missing +
                           "; the header must name t_s,psi_rad,phi_rad,delta_rad");
      header = true;
      continue;
    }
    if (cells.size() != ncols)
      throw CsvError(
          path, lineno,
          "expected " + std::to_string(ncols) + " fields, got " + std::to_string(cells.size()));
    double v[4];
    for (int k = 0; k < 4; ++k) {
      const std::string& s = cells[static_cast<std::size_t>(col[k])];
      const char* b = s.data();
      const char* e = s.data() + s.size();
      auto [p, ec] = std::from_chars(b, e, v[k]);
      if (ec != std::errc() || p != e || s.empty())
        throw CsvError(path, lineno, std::string(names[k]) + " = '" + s + "' is not a number");
      if (!std::isfinite(v[k]))
        throw CsvError(path, lineno, std::string(names[k]) + " = " + s + " is not finite");
    }
    if (!out.t.empty() && !(v[0] > out.t.back())) {
      std::ostringstream os;
      os.precision(17);
      os << "t_s = " << v[0] << " is not greater than the previous t_s = " << out.t.back()
         << " (time must increase strictly)";
      throw CsvError(path, lineno, os.str());
    }
    out.t.push_back(v[0]);
    for (int k = 0; k < 3; ++k) out.x[k].push_back(v[k + 1]);
  }
  if (!header)
    throw CsvError(path, lineno, "no header row (expected t_s,psi_rad,phi_rad,delta_rad)");
  if (out.t.size() < 2)
    throw CsvError(path, lineno, "need at least 2 data rows, got " + std::to_string(out.t.size()));
  return out;
}

}  // namespace spm::studies
