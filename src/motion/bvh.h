// BVH motion files of any hierarchy: a strict, bounded reader (Euler orders per joint, 0–6 channels,
// end sites), forward kinematics and a writer. Real headers lie about their frame count (BEAT v1 says
// 7669 frames at 120 fps over 957 motion lines at 15 fps): the reader counts the motion lines and
// reports the mismatch instead of trusting the header.
#pragma once
#include <cstdint>
#include <istream>
#include <ostream>
#include <string>
#include <vector>

#include "motion/rotation.h"

namespace ha2g::motion {

enum class Channel : uint8_t { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };
const char* channel_name(Channel c);

struct BvhJoint {
  std::string name;
  int parent = -1;             // joint index; −1 for the root
  Vec3 offset{0, 0, 0};        // from the parent, in the parent's frame (file units)
  std::vector<Channel> channels;
  int first_channel = 0;       // index of its first value in a motion line
  bool has_end_site = false;
  Vec3 end_site{0, 0, 0};
  std::vector<int> children;

  EulerOrder rotation_order() const;  // the order of its rotation channels (ZXY when it has none)
  bool has_position() const;
};

struct BvhSkeleton {
  std::vector<BvhJoint> joints;  // depth-first file order: a parent comes before its children
  int n_channels = 0;

  int find(const std::string& name) const;  // −1 when absent
  // For hierarchies built in code: lays the channels out in joint order (which must be depth-first, every
  // parent before its children, as files store them) and links the children. Error when it is not.
  void finalize();
  // "Hips, Spine, …" (every joint name, for error messages listing what a file has).
  std::string joint_list() const;
};

struct BvhLimits {
  uint64_t max_file_bytes = uint64_t(8) << 30;
  uint64_t max_header_bytes = uint64_t(4) << 20;  // HIERARCHY section
  int max_joints = 4096;
  int max_depth = 512;
  size_t max_name = 256;
  int64_t max_frames = int64_t(20) << 20;         // motion lines
  uint64_t max_values = uint64_t(1) << 30;        // frames × channels (4 GiB as float32)
  size_t max_line_bytes = size_t(16) << 20;
  double max_abs_value = 1e7;                     // degrees or file units
};

struct BvhClip {
  BvhSkeleton skeleton;
  int64_t n_frames = 0;         // motion lines found
  int64_t declared_frames = 0;  // "Frames:" of the header
  double frame_time = 0;        // "Frame Time:" of the header (seconds)
  std::vector<float> values;    // n_frames × skeleton.n_channels, channel order of the file

  const float* frame(int64_t t) const { return values.data() + t * skeleton.n_channels; }
  // True when the header's frame count is the number of motion lines.
  bool header_consistent() const { return declared_frames == n_frames; }
};

// Parses BVH text from a stream. Every token, count and number is validated; any problem is an
// ha2g::Error "source: line N: what". `header_only` stops after "Frame Time:" (no motion values kept).
BvhClip parse_bvh(std::istream& in, const std::string& source, const BvhLimits& limits = {}, bool header_only = false);
BvhClip parse_bvh_string(const std::string& text, const std::string& source, const BvhLimits& limits = {});
BvhClip read_bvh(const std::string& path, const BvhLimits& limits = {}, bool header_only = false);

// Forward kinematics of one frame: global rotation and position of every joint (file units and axes).
// `values` holds skeleton.n_channels numbers (nullptr = the rest pose, every channel 0 and positions at
// their offsets). A joint with position channels takes them as its local translation (the absolute
// convention of Blender and three.js: the root's Xposition is where the root is, not an added offset).
struct Pose {
  std::vector<Mat3> rotation;  // global, per joint
  std::vector<Vec3> position;  // global, per joint
};
Pose forward_kinematics(const BvhSkeleton& sk, const float* values);
// The same from local rotations (one per joint) and the root position.
Pose forward_kinematics(const BvhSkeleton& sk, const std::vector<Mat3>& local, const Vec3& root_position);

// Channel values (skeleton.n_channels) of local joint rotations: each rotation written in the joint's own
// Euler order; position channels take the joint's offset (the root's from `root_position`).
void pose_to_channels(const BvhSkeleton& sk, const std::vector<Mat3>& local, const Vec3& root_position, float* out);

// BVH text: the hierarchy of `sk` (its channel layout and end sites unchanged) and `n_frames` lines of values.
void write_bvh(std::ostream& os, const BvhSkeleton& sk, const float* values, int64_t n_frames, double frame_time);
// The same in parts, for writers that make the values a block of frames at a time: the hierarchy and the
// MOTION header (for `n_frames` frames), then the frames' lines (any number of calls, n_frames in all).
void write_bvh_header(std::ostream& os, const BvhSkeleton& sk, int64_t n_frames, double frame_time);
void write_bvh_frames(std::ostream& os, const BvhSkeleton& sk, const float* values, int64_t n_frames);
// Atomic file version.
void write_bvh_file(const std::string& path, const BvhSkeleton& sk, const float* values, int64_t n_frames,
                    double frame_time);

}  // namespace ha2g::motion
