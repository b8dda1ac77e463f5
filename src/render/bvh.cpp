// BVH writer of our own skeletons (see bvh.h): hierarchy from the bone table, swing rotations from the
// bone directions; the BVH text and the rotation maths are motion/'s.
#include "render/bvh.h"

#include <cmath>
#include <functional>
#include <memory>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"
#include "motion/bvh.h"

namespace ha2g {
namespace {

using motion::Mat3;
using motion::Vec3;
using motion::operator*;

// Dataset axes (y down, z away from the camera) → BVH axes (y up, z toward the viewer).
Vec3 to_bvh(const Vec3& v) { return {v[0], -v[1], -v[2]}; }

// The hierarchy: one joint per keypoint, plus a zero-offset branch joint per child bone of a joint with
// several ("<joint>.<child>"), so every bone's direction is set by exactly one rotation. `bone[i]` is the
// bone joint i turns (−1 for none) and `rest_dir[i]` that bone's unit rest direction.
struct Hierarchy {
  motion::BvhSkeleton sk;
  std::vector<int> bone;
  std::vector<Vec3> rest_dir;
};

Hierarchy build_hierarchy(const Skeleton& s, double scale) {
  std::vector<std::vector<int>> child_bones(size_t(s.n_joints));
  for (int b = 0; b < s.n_bones(); ++b) child_bones[size_t(s.bones[size_t(b)].parent)].push_back(b);
  Hierarchy h;
  auto rest = [&](int b) {
    const double* mv = &s.mean_dir_vec[size_t(3 * b)];
    return motion::normalized(to_bvh({mv[0], mv[1], mv[2]}));
  };
  auto add = [&](const std::string& name, int parent, const Vec3& offset, int bone) {
    motion::BvhJoint j;
    j.name = name;
    j.parent = parent;
    j.offset = offset;
    if (parent < 0)
      j.channels = {motion::Channel::Xposition, motion::Channel::Yposition, motion::Channel::Zposition};
    for (auto c : {motion::Channel::Zrotation, motion::Channel::Xrotation, motion::Channel::Yrotation}) j.channels.push_back(c);
    h.sk.joints.push_back(j);
    h.bone.push_back(bone);
    h.rest_dir.push_back(bone >= 0 ? rest(bone) : Vec3{0, 1, 0});
    return int(h.sk.joints.size()) - 1;
  };
  std::function<void(int, int, Vec3)> add_joint = [&](int joint, int parent, Vec3 offset) {
    const auto& cb = child_bones[size_t(joint)];
    const int id = add(s.joint_names[size_t(joint)], parent, offset, cb.size() == 1 ? cb[0] : -1);
    for (int b : cb) {
      const int from = cb.size() == 1 ? id : add(s.joint_names[size_t(joint)] + "." + s.joint_names[size_t(s.bones[size_t(b)].child)], id, {0, 0, 0}, b);
      add_joint(s.bones[size_t(b)].child, from, (s.bones[size_t(b)].length * scale) * rest(b));
    }
    if (cb.empty()) h.sk.joints[size_t(id)].has_end_site = true;  // zero-length end site, as BVH readers expect
  };
  add_joint(0, -1, {0, 0, 0});
  h.sk.finalize();
  return h;
}

}  // namespace

struct BvhFrameWriter::Impl {
  Hierarchy h;
  const Skeleton* sk = nullptr;
  std::vector<float> values;
  std::vector<Mat3> local, global;
};

BvhFrameWriter::BvhFrameWriter(const Skeleton& sk, const BvhOptions& opt) : impl_(std::make_unique<Impl>()) {
  require(opt.scale > 0 && std::isfinite(opt.scale), "bvh", "scale must be positive");
  impl_->sk = &sk;
  impl_->h = build_hierarchy(sk, opt.scale);
  impl_->local.resize(impl_->h.sk.joints.size());
  impl_->global.resize(impl_->h.sk.joints.size());
}

BvhFrameWriter::~BvhFrameWriter() = default;

void BvhFrameWriter::header(std::ostream& os, int64_t n_frames, double fps) const {
  require(n_frames > 0 && fps > 0, "bvh", "no motion to write");
  motion::write_bvh_header(os, impl_->h.sk, n_frames, 1.0 / fps);
}

void BvhFrameWriter::frames(std::ostream& os, const torch::Tensor& unit_dirs) {
  const Hierarchy& h = impl_->h;
  const Skeleton& sk = *impl_->sk;
  const size_t N = h.sk.joints.size();
  const int64_t T = unit_dirs.size(0);
  std::vector<Mat3>& local = impl_->local;
  std::vector<Mat3>& global = impl_->global;
  // A block of frames at a time (double directions, channel values, text), so an hour of motion needs
  // no whole-length buffers.
  const int64_t kBlock = 1024;
  impl_->values.resize(size_t(std::min(T, kBlock)) * size_t(h.sk.n_channels));
  for (int64_t t0 = 0; t0 < T; t0 += kBlock) {
    const int64_t nb = std::min(kBlock, T - t0);
    const torch::Tensor dirs = unit_dirs.narrow(0, t0, nb).to(torch::kFloat64).contiguous();
    const double* d = dirs.data_ptr<double>();
    for (int64_t t = 0; t < nb; ++t) {
      for (size_t i = 0; i < N; ++i) {
        const int p = h.sk.joints[i].parent;
        const Mat3 parent = p < 0 ? motion::identity3() : global[size_t(p)];
        local[i] = motion::identity3();
        if (h.bone[i] >= 0) {
          const double* v = d + (t * sk.n_bones() + h.bone[i]) * 3;
          const Vec3 target = motion::normalized(to_bvh({v[0], v[1], v[2]}));
          // Swing in the parent's frame: where the parent carries the rest direction → the target.
          local[i] = motion::rotation_between(h.rest_dir[i], motion::normalized(motion::rotate(motion::transpose(parent), target)));
        }
        global[i] = motion::mul(parent, local[i]);
      }
      motion::pose_to_channels(h.sk, local, {0, 0, 0}, impl_->values.data() + size_t(t) * size_t(h.sk.n_channels));
    }
    motion::write_bvh_frames(os, h.sk, impl_->values.data(), nb);
  }
}

void write_bvh_stream(std::ostream& os, const Motion& m, const BvhOptions& opt) {
  require(m.skeleton && m.keypoints.defined() && m.n_frames() > 0, "bvh", "no motion to write");
  BvhFrameWriter w(*m.skeleton, opt);
  w.header(os, m.n_frames(), m.fps);
  w.frames(os, unit_directions(m));
}

std::string bvh_string(const Motion& m, const BvhOptions& opt) {
  std::ostringstream os;
  write_bvh_stream(os, m, opt);
  return os.str();
}

void write_bvh(const std::string& path, const Motion& m, const BvhOptions& opt) {
  write_file_atomic(path, [&](std::ostream& os) { write_bvh_stream(os, m, opt); });
}

}  // namespace ha2g
