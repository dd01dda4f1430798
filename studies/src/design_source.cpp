#include "spm/studies/design_source.hpp"

#include <cctype>
#include <fstream>
#include <sstream>
#include <vector>

namespace spm::studies {

using json = nlohmann::json;

namespace {

[[noreturn]] void refuse(const std::string& source, const std::string& why) {
  throw ConfigError(source, {{"", why}});
}

/// "file:17" -> ("file", 17); "file" -> ("file", -1). A colon followed by digits only.
std::pair<std::string, long> split_row(const std::string& source) {
  const std::size_t c = source.rfind(':');
  if (c == std::string::npos || c + 1 == source.size()) return {source, -1};
  for (std::size_t i = c + 1; i < source.size(); ++i)
    if (!std::isdigit(static_cast<unsigned char>(source[i]))) return {source, -1};
  if (source.size() - c - 1 > 12)
    refuse(source, "the row number " + source.substr(c + 1) + " is too large");
  return {source.substr(0, c), std::stol(source.substr(c + 1))};
}

std::string read_file(const std::string& source, const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) refuse(source, "cannot open the design file " + path);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

/// One CSV line's cells (quotes as front.csv writes them: a cell with a comma is quoted).
std::vector<std::string> cells(const std::string& line) {
  std::vector<std::string> out(1);
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char ch = line[i];
    if (quoted) {
      if (ch == '"' && i + 1 < line.size() && line[i + 1] == '"') {
        out.back() += '"';
        ++i;
      } else if (ch == '"') {
        quoted = false;
      } else {
        out.back() += ch;
      }
    } else if (ch == '"') {
      quoted = true;
    } else if (ch == ',') {
      out.emplace_back();
    } else if (ch != '\r') {
      out.back() += ch;
    }
  }
  return out;
}

/// A cell read as the template value's type.
json cell_value(const std::string& source, const std::string& key, const std::string& cell,
                const json& like) {
  auto number = [&](const std::string& s) -> json {
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(s, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != s.size())
      refuse(source, "column " + key + ": \"" + cell + "\" is not a number");
    return like.is_number_integer() && v == static_cast<double>(static_cast<long long>(v))
               ? json(static_cast<long long>(v))
               : json(v);
  };
  auto words = [](const std::string& s) {
    std::vector<std::string> w;
    std::istringstream in(s);
    for (std::string x; in >> x;) w.push_back(x);
    return w;
  };
  if (like.is_number()) return number(cell);
  if (like.is_string()) return cell;
  if (like.is_array() && !like.empty() && like.front().is_array()) {  // "a b c; d e f; ..."
    json rows = json::array();
    std::istringstream in(cell);
    for (std::string row; std::getline(in, row, ';');)
      rows.push_back(cell_value(source, key, row, like.front()));
    return rows;
  }
  if (like.is_array()) {
    json a = json::array();
    const json el = like.empty() ? json(0.0) : like.front();
    for (const auto& w : words(cell)) a.push_back(cell_value(source, key, w, el));
    return a;
  }
  return cell;
}

json design_from_csv(const std::string& source, const std::string& path, long row,
                     const json& like) {
  std::istringstream in(read_file(source, path));
  std::string header;
  if (!std::getline(in, header)) refuse(source, path + " is empty");
  const std::vector<std::string> names = cells(header);
  std::string line;
  long k = 0;
  while (std::getline(in, line))
    if (!line.empty() && k++ == row) break;
  if (k != row + 1 || line.empty())
    refuse(source, path + " has no row " + std::to_string(row) + " (rows are counted from 0, " +
                       "as the report's front designs; it has " + std::to_string(k) + ")");
  const std::vector<std::string> v = cells(line);
  if (v.size() != names.size())
    refuse(source, path + ", row " + std::to_string(row) + ": " + std::to_string(v.size()) +
                       " cells for " + std::to_string(names.size()) + " columns");
  json d = like;
  std::size_t found = 0;
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string& n = names[i];
    const std::size_t dot = n.find('.');
    json* slot = nullptr;
    if (dot == std::string::npos) {
      if (d.contains(n)) slot = &d[n];
    } else if (d.contains(n.substr(0, dot)) && d[n.substr(0, dot)].is_object() &&
               d[n.substr(0, dot)].contains(n.substr(dot + 1))) {
      slot = &d[n.substr(0, dot)][n.substr(dot + 1)];
    }
    if (!slot) continue;  // an objective, a metric, the method
    *slot = cell_value(source, n, v[i], *slot);
    ++found;
  }
  if (found == 0) refuse(source, path + " has no column of a design key");
  return d;
}

}  // namespace

json design_from_source(const std::string& source, const json& like) {
  const auto [path, row] = split_row(source);
  const bool csv = path.size() >= 4 && path.compare(path.size() - 4, 4, ".csv") == 0;
  if (csv) {
    if (row < 0) refuse(source, "a CSV design source names its row: " + path + ":ROW");
    return design_from_csv(source, path, row, like);
  }
  json doc;
  try {
    doc = json::parse(read_file(source, path));
  } catch (const json::parse_error& e) {
    refuse(source, path + " is not JSON: " + e.what());
  }
  if (row >= 0) {  // front.json:17
    if (!doc.contains("front") || !doc["front"].is_array())
      refuse(source, path + " has no \"front\" array (a Pareto study's front.json) to take row " +
                         std::to_string(row) + " from");
    if (static_cast<std::size_t>(row) >= doc["front"].size())
      refuse(source, path + " has no front design " + std::to_string(row) + " (it has " +
                         std::to_string(doc["front"].size()) + ")");
    doc = doc["front"][static_cast<std::size_t>(row)];
  }
  if (doc.contains("best") && doc["best"].is_object() && doc["best"].contains("design"))
    return doc["best"]["design"];  // an optimize study's result.json
  if (doc.contains("design") && doc["design"].is_object()) return doc["design"];
  if (doc.is_object() && doc.contains("alpha1_deg")) return doc;  // a bare design block
  refuse(source, path +
                     " holds no design block (\"design\", or \"best\".\"design\" of a "
                     "result.json)");
}

StudyConfig load_config_with_design(const std::string& path, const std::string& design_source) {
  StudyConfig cfg = load_config(path);
  if (design_source.empty()) return cfg;
  json doc = cfg.resolved;
  doc["design"] = design_from_source(design_source, cfg.resolved["design"]);
  try {
    return parse_config(doc, path, ".");
  } catch (const ConfigError& e) {
    std::vector<ConfigIssue> issues = e.issues();
    for (auto& i : issues)
      if (i.path.rfind("/design", 0) == 0) i.message += " (from --design " + design_source + ")";
    throw ConfigError(path, issues);
  }
}

}  // namespace spm::studies
