// Skeleton drawing with cairo: front view of one frame (fingers visible, colours per side), and PNG output.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "render/motion.h"

namespace ha2g {

struct DrawOptions {
  int width = 640, height = 480;  // one panel
  bool show_joints = true;
  bool show_caption = true;       // label and time in the top-left corner
};

// The 2D framing of a panel: image = (x − cx)·scale + W/2, (y − cy)·scale + H/2 (data y is already down).
struct Framing {
  double cx = 0, cy = 0, scale = 1;
};

// A framing that keeps the whole motion in view: the 0.5 %…99.5 % range of x and y over all frames and
// joints (so a few wild frames don't shrink the figure), with a margin. Several motions side by side get
// the union so they are drawn at the same scale.
Framing fit_framing(const std::vector<const Motion*>& motions, const DrawOptions& opt);

// Draws frame `t` of `m` into a cairo ARGB32 image `pixels` (stride in bytes ≥ 4·width) at column offset
// `x0` (for side-by-side panels). `caption` is printed in the corner with the time.
void draw_frame(uint8_t* pixels, int stride, int x0, const Motion& m, int64_t t, const Framing& f,
                const DrawOptions& opt, const std::string& caption = "");

// One frame as a PNG (atomic). Error when cairo cannot write.
void write_frame_png(const std::string& path, const Motion& m, int64_t t, const DrawOptions& opt = {});

}  // namespace ha2g
