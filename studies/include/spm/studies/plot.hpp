// Plots for the reports, drawn by gnuplot's SVG terminal and returned as inline <svg> text.
#pragma once

#include <string>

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

}  // namespace spm::studies
