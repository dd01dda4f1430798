// Plots drawn later and side by side (Gnuplot::svg_later, draw_pending) are those drawn one at a
// time by Gnuplot::svg: the same SVG text with the same ids, the same notes, the same failure
// records in the same order.
#include <gtest/gtest.h>

#include <regex>
#include <string>
#include <vector>

#include "spm/studies/plot.hpp"

namespace spm::studies {
namespace {

TEST(Plots, DrawnSideBySideAreTheSameAsDrawnOneAtATime) {
  if (!Gnuplot::available()) GTEST_SKIP() << "gnuplot is not installed";
  take_plot_failures();
  // A plot, two gnuplot refuses (failures: an empty range, an undefined name), and two more
  // plots after them: the ids and the failure records follow the plot numbers. Each Gnuplot has
  // its own temporary folder, named in the failure messages: compared without it.
  auto same_folder = [](std::string t) {
    return std::regex_replace(t, std::regex("spmopt-plot-[0-9]+-[A-Za-z0-9]+"), "DIR");
  };
  const std::vector<std::string> scripts = {
      "set title 'sine'\nplot sin(x) title 'a'", "set title 'none'\nplot '-' using 1:2\nNaN NaN\ne",
      "set title 'bad'\nplot this is not gnuplot", "set title 'cosine'\nplot cos(x)",
      "set title 'two'\nplot x, x*x"};
  std::string at_once;
  {
    Gnuplot gp;
    for (const auto& s : scripts) at_once += "<div>" + gp.svg(s) + "</div>\n";
  }
  std::vector<std::string> failures_at_once = take_plot_failures();
  for (auto& f : failures_at_once) f = same_folder(f);
  // In one batch (one gnuplot for all five: the failing ones make it draw them again one at a
  // time), in batches of 2 and 3 plots, in batches of one plot: the same text.
  std::string later;
  for (int jobs : {1, 2, 5}) {
    SCOPED_TRACE(jobs);
    {
      Gnuplot gp;
      later.clear();
      for (const auto& s : scripts) later += "<div>" + gp.svg_later(s) + "</div>\n";
      EXPECT_EQ(later.find("<svg"), std::string::npos);  // nothing drawn yet
      later = gp.draw_pending(later, jobs);
    }
    EXPECT_TRUE(same_folder(later) == same_folder(at_once));  // (not printed: about 40 kB)
    std::vector<std::string> failures_later = take_plot_failures();
    for (auto& f : failures_later) f = same_folder(f);
    EXPECT_EQ(failures_later, failures_at_once);
  }
  // Plots that all draw, in one batch and alone, each after plots that set other options (a
  // log scale, a map view, another size and text mode): the same SVG bytes.
  const std::vector<std::string> good = {
      "set title 'log'\nset logscale y\nset view map\nsplot x*y with pm3d",
      "set title 'sine'\nplot sin(x) title 'a'", "set title 'two'\nplot x, x*x",
      "set title 'keys'\nset key outside\nplot sin(x) title 'first', cos(x) lc rgb '#ff0000' "
      "title 'second', x notitle, x*x dt 2 title 'fourth'",
      "set title 'after'\nset xrange [0:2]\nplot x**3 with points"};
  std::string alone, batched;
  {
    Gnuplot gp;
    for (std::size_t i = 0; i < good.size(); ++i)
      alone += gp.svg(good[i], i == 0 ? 500 : 760, 380, i == 0) + "\n";
  }
  {
    Gnuplot gp;
    for (std::size_t i = 0; i < good.size(); ++i)
      batched += gp.svg_later(good[i], i == 0 ? 500 : 760, 380, i == 0) + "\n";
    batched = gp.draw_pending(batched, 1);
  }
  EXPECT_TRUE(alone == batched);
  EXPECT_TRUE(take_plot_failures().empty());
  ASSERT_EQ(failures_at_once.size(), 2u);
  EXPECT_EQ(failures_at_once[0].rfind("plot 2 (none): ", 0), 0u) << failures_at_once[0];
  EXPECT_EQ(failures_at_once[1].rfind("plot 3 (bad): ", 0), 0u) << failures_at_once[1];
  // Three SVGs, each with its own ids.
  std::size_t svgs = 0;
  for (std::size_t at = 0; (at = later.find("<svg", at)) != std::string::npos; ++at) ++svgs;
  EXPECT_EQ(svgs, 3u);
  for (const char* id : {"id='p1_", "id='p4_", "id='p5_"})
    EXPECT_NE(later.find(id), std::string::npos) << id;
}

}  // namespace
}  // namespace spm::studies
