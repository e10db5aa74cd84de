// PNG plots through gnuplot (gnuplot-iostream). A figure is panels of line series.
#pragma once
#include <gnuplot-iostream.h>

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "errors.hpp"

namespace nlh::app {

struct Series {
  std::string title;
  std::vector<double> x, y;
  std::string style = "lines lw 2";   // gnuplot 'with' clause, e.g. "points pt 7 ps 0.6"
};

struct Panel {
  std::string title, xlabel, ylabel;
  std::vector<Series> series;
  bool logx = false, logy = false;
  std::string extra;                  // raw gnuplot commands (ranges, keys)
};

/// Draws panels side by side (columns) into a PNG; written to a temporary name and renamed.
inline void plot_png(const std::filesystem::path& path, const std::vector<Panel>& panels, int width = 0,
                     int height = 480) {
  if (width == 0) width = 640 * int(std::max<std::size_t>(1, panels.size()));
  const std::filesystem::path temp = path.string() + ".tmp.png";
  {
    Gnuplot gp("gnuplot");
    gp << "set terminal pngcairo size " << width << "," << height << " enhanced font 'Sans,11'\n";
    gp << "set output '" << temp.string() << "'\n";
    if (panels.size() > 1) gp << "set multiplot layout 1," << panels.size() << "\n";
    for (const Panel& p : panels) {
      gp << "reset\nset grid\nset key top right\n";
      gp << "set title '" << p.title << "'\nset xlabel '" << p.xlabel << "'\nset ylabel '" << p.ylabel << "'\n";
      gp << (p.logx ? "set logscale x\n" : "unset logscale x\n");
      gp << (p.logy ? "set logscale y\n" : "unset logscale y\n");
      gp << p.extra << "\n";
      gp << "plot ";
      for (std::size_t i = 0; i < p.series.size(); ++i)
        gp << (i ? ", " : "") << "'-' using 1:2 with " << p.series[i].style << " title '" << p.series[i].title << "'";
      gp << "\n";
      for (const Series& s : p.series) {
        std::vector<std::pair<double, double>> xy;
        for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) xy.emplace_back(s.x[i], s.y[i]);
        if (xy.empty()) xy.emplace_back(0.0, 0.0);
        gp.send1d(xy);
      }
    }
    if (panels.size() > 1) gp << "unset multiplot\n";
    gp << "set output\n";
  }  // closing the pipe waits for gnuplot to finish
  std::error_code ec;
  if (!std::filesystem::exists(temp)) throw InputError(path.string() + ": gnuplot did not write the plot");
  std::filesystem::rename(temp, path, ec);
  if (ec) throw InputError(path.string() + ": cannot rename plot into place: " + ec.message());
}

}  // namespace nlh::app
