// cairo skeleton renderer (see draw.h).
#include "render/draw.h"

#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>

#include "common/atomic_file.h"
#include "common/error.h"

namespace ha2g {
namespace {

struct Rgb {
  double r, g, b;
};
// Left side blue, right side orange, centre (spine, neck, face) light grey: readable on a dark background.
constexpr Rgb kLeft{0.30, 0.62, 1.00}, kRight{1.00, 0.55, 0.20}, kCentre{0.85, 0.85, 0.85};
constexpr Rgb kBackground{0.10, 0.11, 0.13};

Rgb side_colour(const std::string& joint) {
  if (joint.rfind("left", 0) == 0) return kLeft;
  if (joint.rfind("right", 0) == 0) return kRight;
  return kCentre;
}

bool is_finger(const std::string& joint) {
  for (const char* f : {"index", "middle", "pinky", "ring", "thumb"})
    if (joint.find(f) != std::string::npos) return true;
  return false;
}

bool is_face(const std::string& joint) {
  for (const char* f : {"nose", "eye", "ear", "head"})
    if (joint.find(f) != std::string::npos) return true;
  return false;
}

}  // namespace

Framing fit_framing(const std::vector<const Motion*>& motions, const DrawOptions& opt) {
  std::vector<torch::Tensor> xs, ys;
  for (const Motion* m : motions) {
    if (!m || !m->keypoints.defined() || m->n_frames() == 0) continue;
    torch::Tensor k = m->keypoints.to(torch::kFloat32);
    // Subsample long motions: quantiles of 1 h (2.3 M points per axis) would be needlessly slow.
    int64_t step = std::max<int64_t>(1, m->n_frames() / 2000);
    k = k.index({torch::indexing::Slice(torch::indexing::None, torch::indexing::None, step)});
    xs.push_back(k.select(-1, 0).reshape({-1}));
    ys.push_back(k.select(-1, 1).reshape({-1}));
  }
  Framing f;
  if (xs.empty()) return f;
  torch::Tensor x = torch::cat(xs), y = torch::cat(ys);
  auto finite = torch::isfinite(x) & torch::isfinite(y);
  x = x.masked_select(finite);
  y = y.masked_select(finite);
  if (x.numel() == 0) return f;
  auto q = torch::tensor({0.005, 0.995}, torch::kFloat32);
  torch::Tensor qx = torch::quantile(x, q), qy = torch::quantile(y, q);
  double x0 = qx[0].item<double>(), x1 = qx[1].item<double>(), y0 = qy[0].item<double>(), y1 = qy[1].item<double>();
  f.cx = 0.5 * (x0 + x1);
  f.cy = 0.5 * (y0 + y1);
  double w = std::max(x1 - x0, 1e-3), h = std::max(y1 - y0, 1e-3);
  f.scale = 0.8 * std::min(opt.width / w, opt.height / h);
  return f;
}

void draw_frame(uint8_t* pixels, int stride, int x0, const Motion& m, int64_t t, const Framing& f,
                const DrawOptions& opt, const std::string& caption) {
  require(m.skeleton != nullptr && t >= 0 && t < m.n_frames(), "render", "frame out of range");
  require(stride >= 4 * (x0 + opt.width), "render", "image too narrow for the panel");
  const Skeleton& sk = *m.skeleton;
  // A surface over just this panel's pixels (the caller's buffer).
  cairo_surface_t* surf =
      cairo_image_surface_create_for_data(pixels + 4 * x0, CAIRO_FORMAT_ARGB32, opt.width, opt.height, stride);
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surf_guard(surf, cairo_surface_destroy);
  require(cairo_surface_status(surf) == CAIRO_STATUS_SUCCESS, "render", "cairo could not create a surface");
  cairo_t* cr = cairo_create(surf);
  std::unique_ptr<cairo_t, decltype(&cairo_destroy)> cr_guard(cr, cairo_destroy);

  cairo_set_source_rgb(cr, kBackground.r, kBackground.g, kBackground.b);
  cairo_paint(cr);

  torch::Tensor kp = m.keypoints[t].to(torch::kFloat64).contiguous();
  const double* p = kp.data_ptr<double>();
  auto px = [&](int j) { return (p[3 * j] - f.cx) * f.scale + opt.width / 2.0; };
  auto py = [&](int j) { return (p[3 * j + 1] - f.cy) * f.scale + opt.height / 2.0; };
  auto ok = [&](int j) { return std::isfinite(px(j)) && std::isfinite(py(j)); };
  // Line widths scale with the panel so 1280×960 looks like 640×480.
  const double u = opt.height / 480.0;

  cairo_set_line_cap(cr, CAIRO_LINE_CAP_ROUND);
  // Body first, then face, then fingers on top (they are small and must stay visible over the arms).
  for (int pass = 0; pass < 3; ++pass) {
    for (const auto& b : sk.bones) {
      const std::string& name = sk.joint_names[size_t(b.child)];
      const int kind = is_finger(name) ? 2 : is_face(name) ? 1 : 0;
      if (kind != pass || !ok(b.parent) || !ok(b.child)) continue;
      Rgb c = side_colour(name);
      cairo_set_source_rgb(cr, c.r, c.g, c.b);
      cairo_set_line_width(cr, u * (kind == 0 ? 7.0 : kind == 1 ? 3.0 : 2.0));
      cairo_move_to(cr, px(b.parent), py(b.parent));
      cairo_line_to(cr, px(b.child), py(b.child));
      cairo_stroke(cr);
    }
  }
  if (opt.show_joints) {
    for (int j = 0; j < sk.n_joints; ++j) {
      if (!ok(j)) continue;
      const std::string& name = sk.joint_names[size_t(j)];
      double r = u * (is_finger(name) ? 1.6 : 3.5);
      cairo_set_source_rgb(cr, 1, 1, 1);
      cairo_arc(cr, px(j), py(j), r, 0, 2 * M_PI);
      cairo_fill(cr);
    }
  }
  if (opt.show_caption) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%s%s%.2f s", caption.c_str(), caption.empty() ? "" : "  ", double(t) / m.fps);
    cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
    cairo_set_font_size(cr, 16 * u);
    cairo_set_source_rgb(cr, 0.8, 0.8, 0.8);
    cairo_move_to(cr, 10 * u, 24 * u);
    cairo_show_text(cr, buf);
  }
  cairo_surface_flush(surf);
}

void write_frame_png(const std::string& path, const Motion& m, int64_t t, const DrawOptions& opt) {
  require(opt.width > 0 && opt.height > 0 && opt.width <= 8192 && opt.height <= 8192, path, "bad image size");
  cairo_surface_t* surf = cairo_image_surface_create(CAIRO_FORMAT_ARGB32, opt.width, opt.height);
  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> guard(surf, cairo_surface_destroy);
  require(cairo_surface_status(surf) == CAIRO_STATUS_SUCCESS, path, "cairo could not create an image");
  cairo_surface_flush(surf);
  Framing f = fit_framing({&m}, opt);
  draw_frame(cairo_image_surface_get_data(surf), cairo_image_surface_get_stride(surf), 0, m, t, f, opt);
  cairo_surface_mark_dirty(surf);
  const std::string tmp = temp_path_for(path);
  if (cairo_surface_write_to_png(surf, tmp.c_str()) != CAIRO_STATUS_SUCCESS) {
    std::remove(tmp.c_str());
    fail(path, "cannot write the PNG");
  }
  rename_atomic(tmp, path);
}

}  // namespace ha2g
