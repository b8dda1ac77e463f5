// The BC threshold-sweep plot (seed Fig. 1) drawn with cairo: axes, ticks, labels, both angle variants.
#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "common/atomic_file.h"
#include "common/error.h"
#include "eval/beat.h"

namespace ha2g::eval {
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

void draw_series(cairo_t* cr, const Frame& f, const std::vector<SweepPoint>& pts, bool with_mean, double r, double g,
                 double b, bool dashed) {
  cairo_set_source_rgb(cr, r, g, b);
  cairo_set_line_width(cr, 2.0);
  if (dashed) {
    const double d[] = {7.0, 4.0};
    cairo_set_dash(cr, d, 2, 0);
  }
  bool open = false;
  for (const auto& p : pts) {
    const auto& a = with_mean ? p.with_mean : p.without_mean;
    if (!a.defined()) {  // a threshold where no sample had a motion beat: leave a gap, never plot a fake 0
      open = false;
      continue;
    }
    double x = f.px(p.threshold), y = f.py(std::clamp(a.value(), f.ymin, f.ymax));
    if (open) cairo_line_to(cr, x, y);
    else cairo_move_to(cr, x, y);
    open = true;
  }
  cairo_stroke(cr);
  cairo_set_dash(cr, nullptr, 0, 0);
  for (const auto& p : pts) {
    const auto& a = with_mean ? p.with_mean : p.without_mean;
    if (!a.defined()) continue;
    cairo_arc(cr, f.px(p.threshold), f.py(std::clamp(a.value(), f.ymin, f.ymax)), 3.0, 0, 2 * M_PI);
    cairo_fill(cr);
  }
}

}  // namespace

void write_sweep_png(const std::string& path, const std::vector<SweepPoint>& points, const std::string& title) {
  require(!points.empty(), path, "no sweep points to plot");
  const int W = 960, H = 560;
  cairo_surface_t* surf = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, W, H);
  cairo_t* cr = cairo_create(surf);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);

  double tmax = 0;
  for (const auto& p : points) tmax = std::max(tmax, p.threshold);
  // x axis from 0 to the last threshold rounded up to a multiple of 0.05 (0.30 for the standard sweep).
  const double xmax = std::max(0.05, std::ceil(tmax / 0.05 - 1e-9) * 0.05);
  Frame f{80, 50, double(W) - 80 - 240, double(H) - 50 - 70, 0.0, xmax, 0.0, 1.0};  // right margin: legend

  // Grid and ticks.
  cairo_set_font_size(cr, 13);
  cairo_set_line_width(cr, 1.0);
  for (int k = 0; k <= 10; ++k) {
    double y = 0.1 * k, py = f.py(y);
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
  const int nx = int(std::lround(xmax / 0.05));
  for (int k = 0; k <= nx; ++k) {
    double x = 0.05 * k, px = f.px(x);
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
  text_at(cr, "motion-beat threshold", f.x0 + f.w / 2, f.y0 + f.h + 36, 0.5, 0.0);
  cairo_save(cr);
  cairo_translate(cr, 24, f.y0 + f.h / 2);
  cairo_rotate(cr, -M_PI / 2);
  text_at(cr, "Beat Consistency (BC)", 0, 0, 0.5, 0.5);
  cairo_restore(cr);
  cairo_set_font_size(cr, 17);
  text_at(cr, title.empty() ? "BC vs. motion-beat threshold" : title, f.x0 + f.w / 2, 18, 0.5, 0.0);

  draw_series(cr, f, points, true, 0.12, 0.35, 0.75, false);
  draw_series(cr, f, points, false, 0.85, 0.35, 0.10, true);

  // Legend.
  cairo_set_font_size(cr, 13);
  const double lx = f.x0 + f.w + 20, ly = f.y0 + 20;
  const char* names[2] = {"angles + mean dir vec", "angles without mean"};
  const double col[2][3] = {{0.12, 0.35, 0.75}, {0.85, 0.35, 0.10}};
  for (int i = 0; i < 2; ++i) {
    cairo_set_source_rgb(cr, col[i][0], col[i][1], col[i][2]);
    cairo_set_line_width(cr, 2.0);
    if (i == 1) {
      const double d[] = {7.0, 4.0};
      cairo_set_dash(cr, d, 2, 0);
    }
    cairo_move_to(cr, lx, ly + 24 * i);
    cairo_line_to(cr, lx + 30, ly + 24 * i);
    cairo_stroke(cr);
    cairo_set_dash(cr, nullptr, 0, 0);
    cairo_set_source_rgb(cr, 0, 0, 0);
    text_at(cr, names[i], lx + 38, ly + 24 * i, 0.0, 0.5);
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

}  // namespace ha2g::eval
