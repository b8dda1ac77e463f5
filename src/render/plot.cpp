// Line plots drawn with cairo (see plot.h).
#include "render/plot.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "common/atomic_file.h"
#include "common/error.h"

namespace ha2g {
namespace {

struct Frame {
  double x0, y0, w, h;        // plot area in pixels (y0 = top)
  double xmin, xmax, ymin, ymax;
  double px(double x) const { return x0 + (x - xmin) / (xmax - xmin) * w; }
  double py(double y) const { return y0 + h - (y - ymin) / (ymax - ymin) * h; }
};

void text_at(cairo_t* cr, const std::string& s, double x, double y, double align_x, double align_y) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, s.c_str(), &e);
  cairo_move_to(cr, x - e.width * align_x - e.x_bearing, y - e.height * align_y - e.y_bearing);
  cairo_show_text(cr, s.c_str());
}

// A fixed palette, distinguishable in print; series beyond it reuse it with dashes.
constexpr double kPalette[][3] = {{0.12, 0.35, 0.75}, {0.85, 0.35, 0.10}, {0.20, 0.60, 0.25}, {0.60, 0.25, 0.65},
                                  {0.55, 0.45, 0.20}, {0.85, 0.20, 0.45}, {0.25, 0.65, 0.70}, {0.35, 0.35, 0.35}};
constexpr int kPaletteSize = int(sizeof kPalette / sizeof kPalette[0]);

void set_dash(cairo_t* cr, bool dashed) {
  if (dashed) {
    const double d[] = {7.0, 4.0};
    cairo_set_dash(cr, d, 2, 0);
  } else {
    cairo_set_dash(cr, nullptr, 0, 0);
  }
}

void draw_series(cairo_t* cr, const Frame& f, const PlotSeries& s, const double* col, bool dashed) {
  cairo_set_source_rgb(cr, col[0], col[1], col[2]);
  cairo_set_line_width(cr, 2.0);
  set_dash(cr, dashed);
  bool open = false;
  const size_t n = std::min(s.x.size(), s.y.size());
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(s.y[i])) {  // no value at this x: leave a gap, never plot a fake 0
      open = false;
      continue;
    }
    double x = f.px(s.x[i]), y = f.py(std::clamp(s.y[i], f.ymin, f.ymax));
    if (open) cairo_line_to(cr, x, y);
    else cairo_move_to(cr, x, y);
    open = true;
  }
  cairo_stroke(cr);
  set_dash(cr, false);
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(s.y[i])) continue;
    cairo_arc(cr, f.px(s.x[i]), f.py(std::clamp(s.y[i], f.ymin, f.ymax)), 3.0, 0, 2 * M_PI);
    cairo_fill(cr);
  }
}

}  // namespace

void write_line_plot_png(const std::string& path, const LinePlot& plot) {
  require(!plot.series.empty(), path, "no series to plot");
  require(plot.y_max > plot.y_min && plot.y_tick > 0 && plot.x_tick > 0, path, "bad plot axes");
  const int W = 960, H = 560;
  cairo_surface_t* surf = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, W, H);
  cairo_t* cr = cairo_create(surf);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);

  double xmax_data = plot.x_min;
  for (const auto& s : plot.series)
    for (double x : s.x) xmax_data = std::max(xmax_data, x);
  // x axis from x_min to the largest x rounded up to a whole tick (0.30 for the standard BC sweep).
  const double xt = plot.x_tick;
  const double xmax = std::max(plot.x_min + xt, plot.x_min + std::ceil((xmax_data - plot.x_min) / xt - 1e-9) * xt);
  Frame f{80, 50, double(W) - 80 - 240, double(H) - 50 - 70, plot.x_min, xmax, plot.y_min, plot.y_max};  // right margin: legend

  // Grid and ticks.
  cairo_set_font_size(cr, 13);
  cairo_set_line_width(cr, 1.0);
  const int ny = int(std::lround((plot.y_max - plot.y_min) / plot.y_tick));
  for (int k = 0; k <= ny; ++k) {
    double y = plot.y_min + plot.y_tick * k, py = f.py(y);
    cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
    cairo_move_to(cr, f.x0, py);
    cairo_line_to(cr, f.x0 + f.w, py);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_move_to(cr, f.x0 - 5, py);
    cairo_line_to(cr, f.x0, py);
    cairo_stroke(cr);
    char b[16];
    std::snprintf(b, sizeof b, "%.1f", y);
    text_at(cr, b, f.x0 - 9, py, 1.0, 0.5);
  }
  const int nx = int(std::lround((xmax - plot.x_min) / xt));
  for (int k = 0; k <= nx; ++k) {
    double x = plot.x_min + xt * k, px = f.px(x);
    cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
    cairo_move_to(cr, px, f.y0);
    cairo_line_to(cr, px, f.y0 + f.h);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0, 0, 0);
    cairo_move_to(cr, px, f.y0 + f.h);
    cairo_line_to(cr, px, f.y0 + f.h + 5);
    cairo_stroke(cr);
    char b[16];
    std::snprintf(b, sizeof b, "%.2f", x);
    text_at(cr, b, px, f.y0 + f.h + 9, 0.5, 0.0);
  }
  // Axes.
  cairo_set_source_rgb(cr, 0, 0, 0);
  cairo_set_line_width(cr, 1.5);
  cairo_move_to(cr, f.x0, f.y0);
  cairo_line_to(cr, f.x0, f.y0 + f.h);
  cairo_line_to(cr, f.x0 + f.w, f.y0 + f.h);
  cairo_stroke(cr);
  // Labels.
  cairo_set_font_size(cr, 15);
  text_at(cr, plot.x_label, f.x0 + f.w / 2, f.y0 + f.h + 36, 0.5, 0.0);
  cairo_save(cr);
  cairo_translate(cr, 24, f.y0 + f.h / 2);
  cairo_rotate(cr, -M_PI / 2);
  text_at(cr, plot.y_label, 0, 0, 0.5, 0.5);
  cairo_restore(cr);
  cairo_set_font_size(cr, 17);
  text_at(cr, plot.title, f.x0 + f.w / 2, 18, 0.5, 0.0);

  for (size_t i = 0; i < plot.series.size(); ++i) {
    const auto& s = plot.series[i];
    draw_series(cr, f, s, kPalette[i % kPaletteSize], s.dashed || int(i) >= kPaletteSize);
  }

  // Legend.
  cairo_set_font_size(cr, 13);
  const double lx = f.x0 + f.w + 20, ly = f.y0 + 20;
  for (size_t i = 0; i < plot.series.size(); ++i) {
    const double* col = kPalette[i % kPaletteSize];
    cairo_set_source_rgb(cr, col[0], col[1], col[2]);
    cairo_set_line_width(cr, 2.0);
    set_dash(cr, plot.series[i].dashed || int(i) >= kPaletteSize);
    cairo_move_to(cr, lx, ly + 24 * double(i));
    cairo_line_to(cr, lx + 30, ly + 24 * double(i));
    cairo_stroke(cr);
    set_dash(cr, false);
    cairo_set_source_rgb(cr, 0, 0, 0);
    text_at(cr, plot.series[i].name, lx + 38, ly + 24 * double(i), 0.0, 0.5);
  }

  cairo_destroy(cr);
  cairo_surface_flush(surf);
  const std::string tmp = temp_path_for(path);
  cairo_status_t st = cairo_surface_write_to_png(surf, tmp.c_str());
  cairo_surface_destroy(surf);
  if (st != CAIRO_STATUS_SUCCESS) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    fail(path, std::string("cannot write PNG: ") + cairo_status_to_string(st));
  }
  rename_atomic(tmp, path);
}

}  // namespace ha2g
