// Line plots as PNG (cairo): axes, grid, ticks, labels and a legend; series with gaps (NaN). The data
// (common/plot.h) is plain, so every concern can describe a plot without depending on cairo.
#pragma once
#include <string>

#include "common/plot.h"

namespace ha2g {

// Atomic write; Error (naming `path`) when there is nothing to plot or the PNG cannot be written.
void write_line_plot_png(const std::string& path, const LinePlot& plot);

}  // namespace ha2g
