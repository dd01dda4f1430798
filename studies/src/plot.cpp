#include "spm/studies/plot.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <string_view>
#include <system_error>
#include <thread>

#include "spm/studies/output.hpp"
#include "spm/studies/signals.hpp"

extern char** environ;

namespace spm::studies {

Eigen::Vector3d slerp(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double s) {
  const double om = std::acos(std::clamp(a.dot(b), -1.0, 1.0));
  if (om < 1e-9) return a;
  return (std::sin((1 - s) * om) * a + std::sin(s * om) * b) / std::sin(om);
}

namespace fs = std::filesystem;

/// How gnuplot's run ended.
struct GnuplotRun {
  bool stopped = false;  ///< a stop was requested: it was ended
  std::string error;     ///< why it could not run or what ended it; empty when it exited
  int status = 0;        ///< its exit status when it exited
};

namespace {

std::mutex g_failures_m;
std::vector<std::string> g_failures;

constexpr const char* kPlotPrefix = "spmopt-plot-";

/// True if process `pid` exists (it may belong to another user).
bool process_alive(long pid) {
  return pid > 0 && (::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM);
}

/// Removes this user's spmopt-plot-* folders in `tmp` older than an hour whose process (the pid
/// in the name, when there is one) is gone: what a killed run (SIGKILL, a crash) left.
void remove_stale_plot_folders(const fs::path& tmp) {
  std::error_code ec;
  const std::time_t now = std::time(nullptr);
  for (fs::directory_iterator it(tmp, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.rfind(kPlotPrefix, 0) != 0) continue;
    struct stat st {};
    if (::lstat(it->path().c_str(), &st) != 0 || !S_ISDIR(st.st_mode) || st.st_uid != ::getuid() ||
        now - st.st_mtime < 3600)
      continue;
    // spmopt-plot-<pid>-XXXXXX (older tools: spmopt-plot-XXXXXX, no pid).
    const std::string rest = name.substr(std::strlen(kPlotPrefix));
    const auto dash = rest.find('-');
    if (dash != std::string::npos && dash > 0 && rest.find_first_not_of("0123456789") == dash &&
        process_alive(std::stol(rest.substr(0, dash))))
      continue;
    std::error_code rm;
    fs::remove_all(it->path(), rm);
  }
}

std::string read_all(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// `svg` with `pre` after every id=' , id=", href='#, href="# and url(# (the ids made unique
/// to one plot of a page), in one pass.
std::string with_id_prefix(const std::string& svg, const std::string& pre) {
  static constexpr std::string_view kAt[] = {"id='", "id=\"", "href='#", "href=\"#", "url(#"};
  std::string out;
  out.reserve(svg.size() + svg.size() / 16);
  std::size_t from = 0;
  for (std::size_t i = 0; i < svg.size();) {
    const char c = svg[i];
    std::size_t hit = 0;
    if (c == 'i' || c == 'h' || c == 'u')
      for (std::string_view p : kAt)
        if (svg.compare(i, p.size(), p) == 0) {
          hit = p.size();
          break;
        }
    if (!hit) {
      ++i;
      continue;
    }
    out.append(svg, from, i + hit - from);
    out += pre;
    i += hit;
    from = i;
  }
  out.append(svg, from);
  return out;
}

std::string html_escape(const std::string& s) {
  std::string esc;
  for (char c : s)
    esc += c == '<'   ? std::string("&lt;")
           : c == '>' ? std::string("&gt;")
           : c == '&' ? std::string("&amp;")
                      : std::string(1, c);
  return esc;
}

/// The text of the script's first "set title '...'" (gp_quote'd), or empty.
std::string script_title(const std::string& script) {
  const auto p = script.find("set title '");
  if (p == std::string::npos) return "";
  std::string t;
  for (std::size_t i = p + 11; i < script.size(); ++i) {
    if (script[i] == '\'') {
      if (i + 1 < script.size() && script[i + 1] == '\'') {
        t += '\'';
        ++i;
        continue;
      }
      break;
    }
    t += script[i];
  }
  return t;
}

/// The last line of gnuplot's messages that says something (the error), trimmed.
std::string last_message(const std::string& err) {
  std::string best;
  std::istringstream in(err);
  for (std::string line; std::getline(in, line);) {
    const auto b = line.find_first_not_of(" \t^\r");
    if (b != std::string::npos) best = line.substr(b);
  }
  return best;
}

/// What gnuplot's SVG terminal carries from one plot of a session to the next, taken out of a
/// plot's SVG so that it is the same bytes drawn alone or after others in a batch: its empty
/// groups (no-ops whose attributes follow the previous plot's colours) and the hover titles of
/// its plot groups (the previous plot's last key text; alone, "gnuplot_plot_N").
void normalize_svg(std::string& svg) {
  std::string out;
  out.reserve(svg.size());
  std::size_t p = 0;
  for (std::size_t g; (g = svg.find("<g ", p)) != std::string::npos;) {
    const std::size_t gt = svg.find('>', g);
    if (gt == std::string::npos) break;
    if (svg.compare(gt + 1, 5, "\n</g>") == 0) {  // an empty group: dropped
      out.append(svg, p, g - p);
      p = gt + 6;
      if (p < svg.size() && svg[p] == '\n') ++p;
    } else {
      out.append(svg, p, gt + 1 - p);
      p = gt + 1;
    }
  }
  out.append(svg, p);
  const std::string tag = "<g id=\"gnuplot_plot_";
  for (std::size_t at = out.find(tag); at != std::string::npos; at = out.find(tag, at + 1)) {
    const std::size_t gt = out.find('>', at);
    if (gt == std::string::npos) break;
    if (out.compare(gt + 1, 7, "<title>") != 0) continue;
    const std::size_t e = out.find("</title>", gt);
    if (e != std::string::npos) out.erase(gt + 1, e + 8 - (gt + 1));
  }
  svg.swap(out);
}

/// gnuplot's messages for a plot without a single finite point (every value NaN): not a
/// failure of the tool, a property of the data.
bool nothing_finite(const std::string& err) {
  std::string e;
  for (char c : err) e += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (e.find("cannot find or open file") != std::string::npos) return false;  // our file: a fault
  return (e.find("all points") != std::string::npos && e.find("undefined") != std::string::npos) ||
         e.find("no data in plot") != std::string::npos ||
         e.find("no valid points") != std::string::npos;
}

/// strerror and strsignal are not thread-safe (draw_pending runs gnuplot from several threads):
/// glibc's descriptions (static strings), or the number.
std::string error_text(int e) {
  const char* d = ::strerrordesc_np(e);
  return d ? std::string(d) : "error " + std::to_string(e);
}
std::string signal_text(int sig) {
  const char* d = ::sigdescr_np(sig);
  return d ? std::string(d) : "signal " + std::to_string(sig);
}

/// Runs `gnuplot script...` (the scripts in turn, in one gnuplot session) without a shell, stdin
/// and stdout /dev/null, stderr to `err`, in its own process group with the default dispositions
/// of SIGINT, SIGTERM and SIGPIPE; waits for it, ending it (SIGKILL) once a stop is requested.
GnuplotRun run_gnuplot(const std::vector<std::string>& scripts, const std::string& err) {
  GnuplotRun r;
  posix_spawn_file_actions_t fa;
  posix_spawnattr_t at;
  posix_spawn_file_actions_init(&fa);
  posix_spawnattr_init(&at);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&fa, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  sigset_t def, none;
  sigemptyset(&def);
  sigaddset(&def, SIGINT);
  sigaddset(&def, SIGTERM);
  sigaddset(&def, SIGPIPE);
  sigemptyset(&none);
  posix_spawnattr_setsigdefault(&at, &def);
  posix_spawnattr_setsigmask(&at, &none);
  posix_spawnattr_setpgroup(&at, 0);
  posix_spawnattr_setflags(&at,
                           POSIX_SPAWN_SETSIGDEF | POSIX_SPAWN_SETSIGMASK | POSIX_SPAWN_SETPGROUP);
  std::string prog = "gnuplot";
  std::vector<std::string> args(scripts);
  std::vector<char*> argv{prog.data()};
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, "gnuplot", &fa, &at, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&at);
  if (rc != 0) {
    r.error = std::string("gnuplot could not be run: ") + error_text(rc);
    return r;
  }
  int st = 0;
  auto nap = std::chrono::microseconds(500);
  for (;;) {
    const pid_t w = ::waitpid(pid, &st, WNOHANG);
    if (w == pid) break;
    if (w < 0 && errno != EINTR) {
      r.error = std::string("waiting for gnuplot failed: ") + error_text(errno);
      return r;
    }
    if (stop_signal() && !r.stopped) {
      r.stopped = true;
      if (::kill(-pid, SIGKILL) != 0) ::kill(pid, SIGKILL);  // its group: what it started too
    }
    std::this_thread::sleep_for(nap);
    nap = std::min(nap * 2, std::chrono::microseconds(4000));  // a plot takes about 0.1 s
  }
  if (r.stopped) return r;
  if (WIFSIGNALED(st))
    r.error = std::string("gnuplot was killed by signal ") + std::to_string(WTERMSIG(st)) + " (" +
              signal_text(WTERMSIG(st)) + ")";
  else
    r.status = WEXITSTATUS(st);
  return r;
}

}  // namespace

std::vector<std::string> take_plot_failures() {
  std::lock_guard<std::mutex> l(g_failures_m);
  std::vector<std::string> f;
  f.swap(g_failures);
  return f;
}

Gnuplot::Gnuplot() {
  std::error_code ec;
  const fs::path tmp = fs::temp_directory_path(ec);
  if (ec) {
    const char* t = std::getenv("TMPDIR");
    error_ =
        std::string("no usable temporary folder (TMPDIR=") + (t ? t : "") + "): " + ec.message();
    return;
  }
  static std::once_flag cleaned;
  std::call_once(cleaned, [&] { remove_stale_plot_folders(tmp); });
  std::string tmpl = (tmp / (kPlotPrefix + std::to_string(::getpid()) + "-XXXXXX")).string();
  if (!::mkdtemp(tmpl.data())) {
    error_ =
        "cannot create a folder for the plots in " + tmp.string() + ": " + std::strerror(errno);
    return;
  }
  dir_ = tmpl;
}

Gnuplot::~Gnuplot() {
  if (dir_.empty()) return;
  std::error_code ec;
  fs::remove_all(dir_, ec);
}

bool Gnuplot::available() {
  const char* path = std::getenv("PATH");
  std::istringstream in(path ? path : "/usr/local/bin:/usr/bin:/bin");
  for (std::string d; std::getline(in, d, ':');) {
    const fs::path p = fs::path(d.empty() ? "." : d) / "gnuplot";
    if (::access(p.c_str(), X_OK) == 0 && fs::is_regular_file(p)) return true;
  }
  return false;
}

int plot_jobs(int threads) {
  if (threads > 0) return threads;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

std::string gp_quote(const std::string& path) {
  std::string q = "'";
  for (char c : path) q += c == '\'' ? std::string("''") : std::string(1, c);
  return q + "'";
}

std::string Gnuplot::data(const std::string& name, const std::string& content) {
  const std::string path = (fs::path(dir_) / name).string();
  if (!error_.empty()) return path;
  std::ofstream f(path);
  f << content;
  f.close();
  if (!f) error_ = "cannot write the plot data " + path + ": " + std::strerror(errno);
  return path;
}

std::string Gnuplot::failed(int n, const std::string& script, const std::string& why) {
  const std::string title = script_title(script);
  std::string what = "plot " + std::to_string(n);
  if (!title.empty()) what += " (" + title + ")";
  {
    std::lock_guard<std::mutex> l(g_failures_m);
    g_failures.push_back(what + ": " + why);
  }
  return "<p class=\"bad\">Plot failed (the report is incomplete): " + html_escape(what) + ": " +
         html_escape(why) + ".</p>";
}

std::string Gnuplot::svg(const std::string& script, int width, int height, bool enhanced) {
  // Drawn now, alone: the plots waiting for draw_pending wait on.
  std::vector<Pending> waiting;
  waiting.swap(pending_);
  struct Restore {
    std::vector<Pending>& to;
    std::vector<Pending>& from;
    ~Restore() { to = std::move(from); }
  } restore{pending_, waiting};
  return draw_pending(svg_later(script, width, height, enhanced), 1);
}

std::string Gnuplot::svg_later(const std::string& script, int width, int height, bool enhanced) {
  const int n = ++count_;
  std::string note = prepare(n, script, width, height, enhanced);
  if (!note.empty()) return note;
  pending_.push_back({n, script});
  return "\x01plot" + std::to_string(n) + "\x01";
}

std::string Gnuplot::draw_pending(std::string html, int jobs) {
  std::vector<Pending> todo;
  todo.swap(pending_);
  if (todo.empty()) return html;
  // The plots in `jobs` batches of consecutive plots, one gnuplot process each: gnuplot's start
  // (about 30 ms: its 80 shared libraries) is paid once per batch, not once per plot. Each
  // process first draws warm.gp's throwaway plot, so that every plot follows one (the SVG
  // terminal writes its first plot slightly differently): a plot's SVG is the same bytes
  // whatever the batches. A batch that fails is drawn again one plot at a time, so that each
  // plot's outcome (its SVG, its note, its failure) is its own.
  const std::size_t nt =
      std::min<std::size_t>(todo.size(), static_cast<std::size_t>(std::max(1, jobs)));
  std::vector<GnuplotRun> runs(todo.size());
  std::vector<char> ran(todo.size(), 0);
  const std::string warm = (fs::path(dir_) / "warm.gp").string();
  auto base = [&](std::size_t i) {
    return (fs::path(dir_) / ("plot" + std::to_string(todo[i].n))).string();
  };
  std::atomic<std::size_t> next{0};
  // No exception leaves a thread (each plot's becomes its failure), and a thread that cannot be
  // started leaves its batches to the others.
  auto work = [&]() noexcept {
    for (std::size_t b; (b = next.fetch_add(1)) < nt;) {
      const std::size_t lo = b * todo.size() / nt, hi = (b + 1) * todo.size() / nt;
      try {
        if (!stop_signal()) {
          std::vector<std::string> scripts{warm};
          for (std::size_t i = lo; i < hi; ++i) scripts.push_back(base(i) + ".gp");
          const GnuplotRun batch = run_gnuplot(scripts, base(lo) + ".err");
          if (hi - lo == 1 || batch.stopped || (batch.error.empty() && batch.status == 0))
            for (std::size_t i = lo; i < hi; ++i) {
              runs[i] = batch;
              ran[i] = 1;
            }
        }
        for (std::size_t i = lo; i < hi; ++i) {
          if (ran[i]) continue;
          if (stop_signal()) {
            runs[i].stopped = true;
          } else {
            runs[i] = run_gnuplot({warm, base(i) + ".gp"}, base(i) + ".err");
          }
          ran[i] = 1;
        }
      } catch (const std::exception& e) {
        for (std::size_t i = lo; i < hi; ++i)
          if (!ran[i]) {
            runs[i].error = std::string("drawing the plot failed: ") + e.what();
            ran[i] = 1;
          }
      }
    }
  };
  std::vector<std::jthread> threads;
  for (std::size_t t = 1; t < nt; ++t) try {
      threads.emplace_back(work);
    } catch (const std::system_error&) {
      break;  // the calling thread and those started draw every batch
    }
  work();
  threads.clear();  // joins
  // Collected in plot order: the failures are recorded in that order whatever ran first.
  std::map<int, std::string> svgs;
  for (std::size_t i = 0; i < todo.size(); ++i)
    svgs[todo[i].n] = collect(todo[i].n, todo[i].script, runs[i]);
  // Each placeholder replaced, in one pass over the page.
  std::string out;
  out.reserve(html.size());
  std::size_t from = 0;
  for (std::size_t at; (at = html.find("\x01plot", from)) != std::string::npos;) {
    const std::size_t end = html.find('\x01', at + 5);
    if (end == std::string::npos) break;
    const auto it = svgs.find(std::atoi(html.c_str() + at + 5));
    out.append(html, from, at - from);
    if (it != svgs.end())
      out += it->second;
    else
      out.append(html, at, end + 1 - at);  // another Gnuplot's placeholder: left as it is
    from = end + 1;
  }
  out.append(html, from);
  return out;
}

std::string Gnuplot::prepare(int n, const std::string& script, int width, int height,
                             bool enhanced) {
  if (stop_signal()) return "<p class=\"note\">Plot not drawn: the study was stopped.</p>";
  if (!error_.empty()) return failed(n, script, error_);
  const std::string base = (fs::path(dir_) / ("plot" + std::to_string(n))).string();
  if (!warm_written_) {
    std::ofstream w((fs::path(dir_) / "warm.gp").string());
    w << "set terminal svg size 760,380 dynamic noenhanced font 'Helvetica,13' background rgb "
         "'white'\nset output '/dev/null'\nplot [0:1] x notitle\nunset output\n";
    w.close();
    if (!w)
      return failed(n, script,
                    "cannot write the plot script " + dir_ + "/warm.gp: " + std::strerror(errno));
    warm_written_ = true;
  }
  {
    std::ofstream gp(base + ".gp");
    // A batch's plots share one gnuplot session: each starts from gnuplot's defaults.
    gp << "reset session\n"
       << "set terminal svg size " << width << "," << height << " dynamic "
       << (enhanced ? "enhanced" : "noenhanced") << " font 'Helvetica,13' background rgb 'white'\n"
       << "set output " << gp_quote(base + ".svg") << "\n"
       << "set encoding utf8\n"
       << script << "\nunset output\n";
    gp.close();
    if (!gp)
      return failed(n, script,
                    "cannot write the plot script " + base + ".gp: " + std::strerror(errno));
  }
  return "";
}

std::string Gnuplot::collect(int n, const std::string& script, const GnuplotRun& run) {
  const std::string base = (fs::path(dir_) / ("plot" + std::to_string(n))).string();
  if (run.stopped) return "<p class=\"note\">Plot not drawn: the study was stopped.</p>";
  if (!run.error.empty()) return failed(n, script, run.error);
  std::string svg = read_all(base + ".svg");
  const std::string err = read_all(base + ".err");
  if (run.status != 0 || svg.find("<svg") == std::string::npos) {
    const std::string msg = last_message(err);
    // A plot without a finite point (e.g. the split undefined on every sample, or every design
    // infeasible) is a note in the report; anything else is a failure.
    if (run.status == 1 && nothing_finite(err))
      return "<p class=\"note\">Plot omitted: nothing finite to draw (gnuplot: " +
             html_escape(msg) + ").</p>";
    std::string why = run.status != 0 ? "gnuplot exited with status " + std::to_string(run.status)
                                      : "gnuplot wrote no SVG (" + base + ".svg)";
    if (!msg.empty()) why += ": " + msg;
    return failed(n, script, why);
  }
  svg = svg.substr(svg.find("<svg"));
  normalize_svg(svg);
  // Ids unique per plot: several SVGs share one HTML document.
  const std::string pre = "p" + std::to_string(n) + "_";
  return with_id_prefix(svg, pre);
}

std::string gp_num(double v) { return std::isfinite(v) ? fmt17(v) : std::string("NaN"); }

std::string series_data(const TimeSeries& s) {
  std::string d = "# t thetadot1..3 tau1..3 acc1..3 vel1..3 grav1..3 cond clearance_deg\n";
  for (std::size_t k = 0; k < s.t.size(); ++k) {
    if (k % 4096 == 0 && k > 0 && stop_signal()) break;  // no plot is drawn after a stop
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
  return gp.svg_later(s);
}

}  // namespace spm::studies
