#include "spm/studies/plot.hpp"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace spm::studies {

namespace fs = std::filesystem;

Gnuplot::Gnuplot() {
  std::string tmpl = (fs::temp_directory_path() / "spmopt-plot-XXXXXX").string();
  if (!::mkdtemp(tmpl.data()))
    throw std::runtime_error("cannot create a temporary folder for plots");
  dir_ = tmpl;
}

Gnuplot::~Gnuplot() {
  std::error_code ec;
  fs::remove_all(dir_, ec);
}

bool Gnuplot::available() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

std::string gp_quote(const std::string& path) {
  std::string q = "'";
  for (char c : path) q += c == '\'' ? std::string("''") : std::string(1, c);
  return q + "'";
}

std::string Gnuplot::data(const std::string& name, const std::string& content) {
  const std::string path = (fs::path(dir_) / name).string();
  std::ofstream(path) << content;
  return path;
}

namespace {
std::string read_all(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}
void replace_all(std::string& s, const std::string& from, const std::string& to) {
  for (std::size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + to.size()))
    s.replace(p, from.size(), to);
}
}  // namespace

std::string Gnuplot::svg(const std::string& script, int width, int height, bool enhanced) {
  const int n = ++count_;
  const std::string base = (fs::path(dir_) / ("plot" + std::to_string(n))).string();
  {
    std::ofstream gp(base + ".gp");
    gp << "set terminal svg size " << width << "," << height << " dynamic "
       << (enhanced ? "enhanced" : "noenhanced") << " font 'Helvetica,13' background rgb 'white'\n"
       << "set output " << gp_quote(base + ".svg") << "\n"
       << "set encoding utf8\n"
       << script << "\nunset output\n";
  }
  const std::string cmd = "gnuplot " + gp_quote(base + ".gp") + " 2> " + gp_quote(base + ".err");
  const int rc = std::system(cmd.c_str());
  std::string svg = read_all(base + ".svg");
  if (rc != 0 || svg.find("<svg") == std::string::npos) {
    // A plot that cannot be drawn (typically: no finite point, e.g. the split undefined on every
    // sample, or every design infeasible) is a note in the report, never a failed run.
    std::string err = read_all(base + ".err");
    const auto p = err.find_last_of('"');
    if (p != std::string::npos && p + 1 < err.size()) err = err.substr(p + 1);
    std::string esc;
    for (char c : err)
      esc += c == '<'   ? std::string("&lt;")
             : c == '>' ? std::string("&gt;")
             : c == '&' ? std::string("&amp;")
                        : std::string(1, c);
    return "<p class=\"note\">Plot omitted: nothing finite to draw (gnuplot: " + esc + ").</p>";
  }
  svg = svg.substr(svg.find("<svg"));
  // Ids unique per plot: several SVGs share one HTML document.
  const std::string pre = "p" + std::to_string(n) + "_";
  replace_all(svg, "id='", "id='" + pre);
  replace_all(svg, "id=\"", "id=\"" + pre);
  replace_all(svg, "href='#", "href='#" + pre);
  replace_all(svg, "href=\"#", "href=\"#" + pre);
  replace_all(svg, "url(#", "url(#" + pre);
  return svg;
}

}  // namespace spm::studies
