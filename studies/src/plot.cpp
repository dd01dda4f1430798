#include "spm/studies/plot.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "spm/studies/output.hpp"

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

std::string gp_num(double v) { return std::isfinite(v) ? fmt17(v) : std::string("NaN"); }

std::string series_data(const TimeSeries& s) {
  std::string d = "# t thetadot1..3 tau1..3 acc1..3 vel1..3 grav1..3 cond clearance_deg\n";
  for (std::size_t k = 0; k < s.t.size(); ++k) {
    d += gp_num(s.t[k]);
    for (const auto* v : {&s.thetadot[k], &s.tau[k], &s.tau_acc[k], &s.tau_vel[k], &s.tau_grav[k]})
      for (int i = 0; i < 3; ++i) d += ' ' + gp_num((*v)[i]);
    d += ' ' + gp_num(s.cond[k]);
    d += ' ' + gp_num(k < s.link_clearance_deg.size() ? s.link_clearance_deg[k] : NAN) + '\n';
  }
  return d;
}

const char* const kJointColors[3] = {"#1f77b4", "#d62728", "#2ca02c"};

std::string line_plot(Gnuplot& gp, const std::string& file, const std::string& title,
                      const std::string& ylabel, int first_col, const std::string& name,
                      int dashed_first_col, const std::string& dashed_name) {
  std::string s = "set title " + gp_quote(title) + "\nset xlabel 'time t (s)'\nset ylabel " +
                  gp_quote(ylabel) + "\nset grid\nset key outside right top\nplot ";
  for (int i = 0; i < 3; ++i) {
    s += (i ? ", " : "") + gp_quote(file) + " using 1:" + std::to_string(first_col + i) +
         " with lines lw 2 lc rgb '" + kJointColors[i] + "' title " +
         gp_quote(name + std::to_string(i + 1));
  }
  if (dashed_first_col)
    for (int i = 0; i < 3; ++i)
      s += ", " + gp_quote(file) + " using 1:" + std::to_string(dashed_first_col + i) +
           " with lines lw 2 dt 2 lc rgb '" + kJointColors[i] + "' title " +
           gp_quote(dashed_name + std::to_string(i + 1));
  return gp.svg(s);
}

}  // namespace spm::studies
