// Plots for the reports, drawn by gnuplot's SVG terminal and returned as inline <svg> text.
#pragma once

#include <string>

#include "spm/evaluate.hpp"

namespace spm::studies {

class Gnuplot {
 public:
  Gnuplot();  ///< a private temporary folder for data and scripts
  ~Gnuplot();
  Gnuplot(const Gnuplot&) = delete;
  Gnuplot& operator=(const Gnuplot&) = delete;

  /// True if the gnuplot program can be run.
  static bool available();
  /// Writes a data file in the temporary folder and returns its path.
  std::string data(const std::string& name, const std::string& content);
  /// Runs `script` (after a "set terminal svg" line) and returns the <svg> element with its
  /// ids made unique to this plot. `enhanced`: gnuplot's enhanced text (x_i as a subscript);
  /// off by default so that names such as tau_acc1 print as written.
  /// A plot gnuplot cannot draw (no finite point) comes back as an HTML note instead.
  std::string svg(const std::string& script, int width = 760, int height = 380,
                  bool enhanced = false);

 private:
  std::string dir_;
  int count_ = 0;
};

/// Quotes a path for a gnuplot script ('...').
std::string gp_quote(const std::string& path);

/// A number in a gnuplot data file: 17 significant digits, NaN where undefined.
std::string gp_num(double v);
/// A time series as gnuplot data, one sample a line: t (column 1), thetadot1..3 (2-4), tau1..3
/// (5-7), tau_acc1..3 (8-10), tau_vel1..3 (11-13), tau_grav1..3 (14-16), cond (17).
std::string series_data(const TimeSeries& s);
/// The colour of each joint's line.
extern const char* const kJointColors[3];
/// The three joints' columns first_col.. of `file` against time, solid; with dashed_first_col,
/// three more columns dashed.
std::string line_plot(Gnuplot& gp, const std::string& file, const std::string& title,
                      const std::string& ylabel, int first_col, const std::string& name,
                      int dashed_first_col = 0, const std::string& dashed_name = "");

}  // namespace spm::studies
