// Plots for the reports, drawn by gnuplot's SVG terminal and returned as inline <svg> text.
// gnuplot runs without a shell (an argument vector), in its own process group (a terminal's
// Ctrl-C reaches spmopt, which then stops it), in a private temporary folder removed on every
// exit path. A plot that fails is recorded (take_plot_failures) and said so in the report.
#pragma once

#include <string>
#include <vector>

#include "spm/evaluate.hpp"

namespace spm::studies {

struct GnuplotRun;  ///< how one gnuplot run ended (plot.cpp)

class Gnuplot {
 public:
  /// A private temporary folder for data and scripts: $TMPDIR/spmopt-plot-<pid>-XXXXXX (mkdtemp;
  /// the first one of a process also removes this user's such folders older than an hour whose
  /// process is gone: left by a killed run). A folder that cannot be made makes every plot a
  /// failure, never an exception.
  Gnuplot();
  ~Gnuplot();  ///< removes the folder
  Gnuplot(const Gnuplot&) = delete;
  Gnuplot& operator=(const Gnuplot&) = delete;

  /// True if the gnuplot program can be run.
  static bool available();
  /// Writes a data file in the temporary folder and returns its path (a failure to write it
  /// makes the next plots failures).
  std::string data(const std::string& name, const std::string& content);
  /// Runs `script` (after a "set terminal svg" line) and returns the <svg> element with its
  /// ids made unique to this plot. `enhanced`: gnuplot's enhanced text (x_i as a subscript);
  /// off by default so that names such as tau_acc1 print as written.
  /// A plot gnuplot cannot draw (no finite point) comes back as an HTML note instead. Any other
  /// failure (the folder or a file not writable, gnuplot not run, killed, failing, no SVG) comes
  /// back as a "Plot failed" note with the reason, recorded for take_plot_failures(). Once a stop
  /// is requested (signals.hpp) no plot is drawn and a running gnuplot is ended.
  std::string svg(const std::string& script, int width = 760, int height = 380,
                  bool enhanced = false);
  /// The same plot, drawn later by draw_pending: returns a placeholder for the <svg> (or the
  /// note, at once, where svg() would not run gnuplot).
  std::string svg_later(const std::string& script, int width = 760, int height = 380,
                        bool enhanced = false);
  /// Draws every svg_later plot, in up to `jobs` gnuplot processes at once (each drawing a batch
  /// of plots), and returns `html` with each placeholder replaced by what svg() would have
  /// returned (the same bytes, ids and notes, the same failure records in the same order).
  std::string draw_pending(std::string html, int jobs);

 private:
  struct Pending {
    int n;
    std::string script;
  };
  /// Writes plot n's script; a note instead when the plot is not to be drawn, else empty.
  std::string prepare(int n, const std::string& script, int width, int height, bool enhanced);
  /// Plot n's <svg> (or note) after its gnuplot run.
  std::string collect(int n, const std::string& script, const GnuplotRun& run);
  std::vector<Pending> pending_;
  /// The note for a failed plot; records "plot N (title): why" for take_plot_failures().
  std::string failed(int n, const std::string& script, const std::string& why);
  std::string dir_;
  std::string error_;  ///< why no plot can be drawn (the folder or a data file), or empty
  int count_ = 0;
  bool warm_written_ = false;  ///< warm.gp, which every gnuplot run draws first, is written
};

/// The plots that failed since the last call (each "plot N (title): why"), and forgets them.
std::vector<std::string> take_plot_failures();

/// How many gnuplot processes a report's draw_pending runs at once: the study's threads
/// (`threads` <= 0: the machine's).
int plot_jobs(int threads);

/// Quotes a path for a gnuplot script ('...').
std::string gp_quote(const std::string& path);

/// A number in a gnuplot data file: 17 significant digits, NaN where undefined.
std::string gp_num(double v);
/// A time series as gnuplot data, one sample a line: t (column 1), thetadot1..3 (2-4), tau1..3
/// (5-7), tau_acc1..3 (8-10), tau_vel1..3 (11-13), tau_grav1..3 (14-16), cond (17). Cut short
/// once a stop is requested (no plot is drawn then).
std::string series_data(const TimeSeries& s);
/// The point at share s in [0, 1] of the great-circle arc from unit vector a to unit vector b
/// (a link's arc, as the reports draw mechanisms); a when they coincide.
Eigen::Vector3d slerp(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double s);
/// The colour of each joint's line.
extern const char* const kJointColors[3];
/// The three joints' columns first_col.. of `file` against time, solid; with dashed_first_col,
/// three more columns dashed. Drawn later (svg_later): the caller's draw_pending draws it.
std::string line_plot(Gnuplot& gp, const std::string& file, const std::string& title,
                      const std::string& ylabel, int first_col, const std::string& name,
                      int dashed_first_col = 0, const std::string& dashed_name = "");

}  // namespace spm::studies
