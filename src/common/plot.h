// Plot data (series of x/y values with a title and axes): produced by any concern, drawn by render/plot.h.
#pragma once
#include <string>
#include <vector>

namespace ha2g {

struct PlotSeries {
  std::string name;       // legend entry
  std::vector<double> x;  // same length as y
  std::vector<double> y;  // NaN = no value here (the line breaks; never plotted as 0)
  bool dashed = false;
};

struct LinePlot {
  std::string title, x_label, y_label;
  double y_min = 0.0, y_max = 1.0, y_tick = 0.1;
  double x_min = 0.0, x_tick = 0.05;  // x axis runs to the largest x rounded up to a whole tick
  std::vector<PlotSeries> series;     // coloured from a fixed palette in order
};

}  // namespace ha2g
