// PNG plots through gnuplot (gnuplot-iostream). A figure is panels of line series.
#pragma once
#include <boost/tuple/tuple.hpp>
#include <gnuplot-iostream.h>

#include <algorithm>
#include <cmath>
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

/// Renames the plot gnuplot wrote to `temp` onto `path`, or says why there is none.
inline void move_plot_into_place(const std::filesystem::path& temp, const std::filesystem::path& path) {
  if (!std::filesystem::exists(temp)) throw InputError(path.string() + ": gnuplot did not write the plot");
  std::error_code ec;
  std::filesystem::rename(temp, path, ec);
  if (ec) throw InputError(path.string() + ": cannot rename plot into place: " + ec.message());
}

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
  move_plot_into_place(temp, path);
}

/// A map of values on rectangular cells (a binned surface); empty cells are simply not listed.
struct MapPanel {
  std::string title, xlabel, ylabel;
  std::vector<double> x, y, half_dx, half_dy, value;   // cell centre, half widths, colour value
};

/// Draws maps in a rows x columns grid into a PNG with one symmetric blue-white-red colour scale
/// (+- the largest |value| over all panels, so the panels compare); temporary name, then renamed.
inline void plot_maps_png(const std::filesystem::path& path, const std::vector<MapPanel>& panels, int rows, int columns,
                          int width = 1500, int height = 900) {
  double vmax = 0;
  for (const MapPanel& p : panels)
    for (double v : p.value) vmax = std::max(vmax, std::abs(v));
  if (!(vmax > 0)) vmax = 1;
  const std::filesystem::path temp = path.string() + ".tmp.png";
  {
    Gnuplot gp("gnuplot");
    gp << "set terminal pngcairo size " << width << "," << height << " enhanced font 'Sans,10'\n";
    gp << "set output '" << temp.string() << "'\n";
    gp << "set multiplot layout " << rows << "," << columns << "\n";
    for (const MapPanel& p : panels) {
      gp << "reset\nset palette defined (-1 '#2166ac', 0 '#f7f7f7', 1 '#b2182b')\n";
      gp << "set cbrange [" << -vmax << ":" << vmax << "]\nset grid front\n";
      gp << "set title \"" << p.title << "\" noenhanced\nset xlabel \"" << p.xlabel << "\"\nset ylabel \"" << p.ylabel << "\"\n";
      gp << "plot '-' using 1:2:3:4:5 with boxxyerror fs solid 1.0 noborder lc palette notitle\n";
      std::vector<boost::tuple<double, double, double, double, double>> rows_of_cells;
      for (std::size_t i = 0; i < p.value.size(); ++i)
        rows_of_cells.emplace_back(p.x[i], p.y[i], p.half_dx[i], p.half_dy[i], p.value[i]);
      if (rows_of_cells.empty()) rows_of_cells.emplace_back(0.0, 0.0, 0.0, 0.0, 0.0);
      gp.send1d(rows_of_cells);
    }
    gp << "unset multiplot\nset output\n";
  }  // closing the pipe waits for gnuplot to finish
  move_plot_into_place(temp, path);
}

}  // namespace nlh::app
