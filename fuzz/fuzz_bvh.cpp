// libFuzzer target: the BVH reader must reject any malformed file with ha2g::Error (never crash, hang or
// allocate without bound), and what it accepts must survive FK and a write/read round trip.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "common/error.h"
#include "motion/bvh.h"
#include "seeds.h"

namespace {

const char* kSeed = R"(HIERARCHY
ROOT Hips
{
	OFFSET 0 90 0
	CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
	JOINT Spine
	{
		OFFSET 0 10 -2
		CHANNELS 3 Zrotation Yrotation Xrotation
		JOINT Head
		{
			OFFSET 0 30 0
			CHANNELS 3 Xrotation Yrotation Zrotation
			End Site
			{
				OFFSET 0 10 0
			}
		}
	}
	JOINT Leg
	{
		OFFSET 10 0 0
		CHANNELS 0
		End Site
		{
			OFFSET 0 -40 0
		}
	}
}
MOTION
Frames: 2
Frame Time: 0.0333333
1 90 2 10 20 30 5 -15 25 40 -50 60
0 91 0 0 0 0 0 0 0 0 0 90
)";

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  std::string lying = kSeed;
  lying.replace(lying.find("Frames: 2"), 9, "Frames: 7669");
  ha2g::fuzz::write_seeds_if_asked({{"small.bvh", kSeed}, {"lying_header.bvh", lying}});
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  ha2g::motion::BvhLimits lim;
  lim.max_header_bytes = 1 << 16;
  lim.max_joints = 256;
  lim.max_frames = 4096;
  lim.max_values = 1 << 20;
  lim.max_line_bytes = 1 << 16;
  ha2g::motion::BvhClip c;
  try {
    c = ha2g::motion::parse_bvh_string(std::string(reinterpret_cast<const char*>(data), size), "fuzz.bvh", lim);
  } catch (const ha2g::Error&) {
    return 0;
  }
  for (int64_t t = 0; t < std::min<int64_t>(c.n_frames, 4); ++t) (void)ha2g::motion::forward_kinematics(c.skeleton, c.frame(t));
  // What was accepted must write and read back with the same shape.
  std::ostringstream os;
  ha2g::motion::write_bvh(os, c.skeleton, c.values.data(), c.n_frames, c.frame_time);
  ha2g::motion::BvhLimits big;
  ha2g::motion::BvhClip d = ha2g::motion::parse_bvh_string(os.str(), "rewritten.bvh", big);
  if (d.skeleton.joints.size() != c.skeleton.joints.size() || d.n_frames != c.n_frames ||
      d.skeleton.n_channels != c.skeleton.n_channels)
    std::abort();
  return 0;
}
