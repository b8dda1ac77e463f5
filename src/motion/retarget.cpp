// BVH → keypoints and keypoints → BVH on any hierarchy (see retarget.h).
#include "motion/retarget.h"

#include <algorithm>
#include <cmath>
#include <functional>

#include "common/error.h"
#include "motion/keypoints.h"

namespace ha2g::motion {
namespace {

// Per keypoint of a skeleton: where it sits on the BVH hierarchy.
struct Attachment {
  int joint = -1;
  Vec3 offset{0, 0, 0};
  bool rigid_point = false;  // a point away from the joint (moves with the joint's own rotation)
};

std::vector<Attachment> attachments(const ResolvedMap& map, const Skeleton& sk) {
  std::vector<Attachment> a(size_t(sk.n_joints));
  for (int k = 0; k < sk.n_joints; ++k) {
    const int ki = keypoint_index(sk.joint_names[size_t(k)]);
    require(ki >= 0, "joint map", "keypoint '" + sk.joint_names[size_t(k)] + "' has no name in the map vocabulary");
    a[size_t(k)].joint = map.joint[size_t(ki)];
    a[size_t(k)].offset = map.offset[size_t(ki)];
    a[size_t(k)].rigid_point = map.has_offset[size_t(ki)] && norm(map.offset[size_t(ki)]) > 0;
  }
  return a;
}

Vec3 point_of(const Pose& p, const Attachment& a) {
  return p.position[size_t(a.joint)] + rotate(p.rotation[size_t(a.joint)], a.offset);
}

}  // namespace

std::vector<float> bvh_to_keypoints(const BvhClip& clip, const ResolvedMap& map, const Skeleton& sk) {
  require_complete(map, sk, "the BVH file");
  const auto att = attachments(map, sk);
  const int64_t T = clip.n_frames, J = sk.n_joints;
  std::vector<float> out(size_t(T * J * 3));
  for (int64_t t = 0; t < T; ++t) {
    const Pose p = forward_kinematics(clip.skeleton, clip.frame(t));
    for (int64_t k = 0; k < J; ++k) {
      const Vec3 x = point_of(p, att[size_t(k)]);
      for (int c = 0; c < 3; ++c) out[size_t((t * J + k) * 3 + c)] = float(x[size_t(c)]);
    }
  }
  transform_keypoints(out, mul(camera_to_dataset(sk), map.bvh_to_camera), map.metres_per_unit);
  return out;
}

namespace {

// The hierarchy-dependent part of retargeting, computed once per character.
struct Plan {
  const BvhSkeleton& bvh;
  const Skeleton& sk;
  std::vector<Attachment> att;
  Pose rest;
  std::vector<Vec3> rest_point;              // per keypoint, rest position of its attachment
  std::vector<int> mapped_parent;            // per keypoint: nearest mapped ancestor keypoint, −1 for anchors
  std::vector<std::vector<int>> targets;     // per BVH joint: keypoints it aims at (primary first)
  std::vector<int> subtree_end;              // per BVH joint: one past its last descendant (DFS order)
  std::vector<bool> can_rotate;              // three rotation channels
  std::vector<bool> orient_fit;              // per BVH joint: it carries ≥ 2 rigid points and aims at nothing else
  std::vector<double> rest_length;           // per keypoint: rest distance to its mapped parent

  Plan(const BvhSkeleton& b, const Skeleton& s, const ResolvedMap& map) : bvh(b), sk(s) {
    att = attachments(map, sk);
    const int N = int(bvh.joints.size());
    for (int i = 0; i < N; ++i)
      require(bvh.joints[size_t(i)].parent < i, "retarget", "the BVH joints are not in depth-first order");
    rest = forward_kinematics(bvh, nullptr);
    for (int k = 0; k < sk.n_joints; ++k)
      rest_point.push_back(att[size_t(k)].joint >= 0 ? point_of(rest, att[size_t(k)]) : Vec3{0, 0, 0});

    std::vector<int> parent_kp(size_t(sk.n_joints), -1);
    for (const auto& bone : sk.bones) parent_kp[size_t(bone.child)] = bone.parent;
    mapped_parent.assign(size_t(sk.n_joints), -1);
    for (int k = 0; k < sk.n_joints; ++k) {
      int a = parent_kp[size_t(k)];
      while (a >= 0 && att[size_t(a)].joint < 0) a = parent_kp[size_t(a)];
      mapped_parent[size_t(k)] = a;
    }
    rest_length.assign(size_t(sk.n_joints), 0.0);
    for (int k = 0; k < sk.n_joints; ++k)
      if (att[size_t(k)].joint >= 0 && mapped_parent[size_t(k)] >= 0)
        rest_length[size_t(k)] = norm(rest_point[size_t(k)] - rest_point[size_t(mapped_parent[size_t(k)])]);

    // Keypoints sitting at a joint, and rigid points carried by it.
    std::vector<std::vector<int>> at_joint(static_cast<size_t>(N)), carried(static_cast<size_t>(N));
    for (int k = 0; k < sk.n_joints; ++k) {
      const Attachment& a = att[size_t(k)];
      if (a.joint < 0) continue;
      (a.rigid_point ? carried : at_joint)[size_t(a.joint)].push_back(k);
    }
    // A joint aims at the keypoints it moves that no mapped joint below it positions first.
    std::function<void(int, std::vector<int>&)> collect = [&](int c, std::vector<int>& out) {
      if (!at_joint[size_t(c)].empty()) {
        out.insert(out.end(), at_joint[size_t(c)].begin(), at_joint[size_t(c)].end());
        return;
      }
      out.insert(out.end(), carried[size_t(c)].begin(), carried[size_t(c)].end());
      for (int ch : bvh.joints[size_t(c)].children) collect(ch, out);
    };
    targets.resize(size_t(N));
    subtree_end.resize(size_t(N));
    can_rotate.resize(size_t(N));
    orient_fit.resize(size_t(N));
    for (int j = N - 1; j >= 0; --j) {
      const BvhJoint& bj = bvh.joints[size_t(j)];
      int end = j + 1;
      for (int ch : bj.children) end = std::max(end, subtree_end[size_t(ch)]);
      subtree_end[size_t(j)] = end;
      int rot = 0;
      for (Channel c : bj.channels) rot += c >= Channel::Xrotation;
      can_rotate[size_t(j)] = rot == 3;
      std::vector<int>& t = targets[size_t(j)];
      t = carried[size_t(j)];
      for (int ch : bj.children) collect(ch, t);
      // Primary target: the keypoint first in the skeleton's order (spine → neck, neck → nose, wrist → index).
      std::sort(t.begin(), t.end());
      t.erase(std::unique(t.begin(), t.end()), t.end());
      orient_fit[size_t(j)] = carried[size_t(j)].size() >= 2 && t.size() == carried[size_t(j)].size();
    }
  }
};

}  // namespace

std::vector<float> keypoints_to_bvh(const float* kp, int64_t T, const Skeleton& sk, const BvhSkeleton& target,
                                    const ResolvedMap& map, const RetargetOptions& opt, RetargetStats* stats) {
  require(T > 0, "retarget", "no frames");
  const Plan plan(target, sk, map);
  const int N = int(target.joints.size());
  const int J = sk.n_joints;
  bool any = false;
  for (const auto& a : plan.att) any |= a.joint >= 0;
  require(any, map.name, "maps none of the keypoints of " + sk.name);
  // Keypoints (dataset axes) → the character's axes.
  const Mat3 to_bvh = transpose(mul(camera_to_dataset(sk), map.bvh_to_camera));
  std::vector<float> out(size_t(T) * size_t(target.n_channels));
  std::vector<Mat3> local(static_cast<size_t>(N));
  std::vector<Vec3> q(static_cast<size_t>(J)), dir(static_cast<size_t>(J)), shape(static_cast<size_t>(J));
  Pose pose = plan.rest;
  double cos_sum = 0, cos_min = 1;
  int64_t cos_n = 0;
  const Vec3 root_pos = plan.rest.position[0];

  // Re-poses joint j's subtree after its local rotation changed.
  auto refresh = [&](int j) {
    for (int i = j; i < plan.subtree_end[size_t(j)]; ++i) {
      const BvhJoint& b = target.joints[size_t(i)];
      if (b.parent < 0) {
        pose.rotation[size_t(i)] = local[size_t(i)];
        pose.position[size_t(i)] = root_pos;
      } else {
        const size_t p = size_t(b.parent);
        pose.rotation[size_t(i)] = mul(pose.rotation[p], local[size_t(i)]);
        if (i != j) pose.position[size_t(i)] = pose.position[p] + rotate(pose.rotation[p], b.offset);
      }
    }
  };
  // Turns joint j by `delta` (a rotation in world axes about the joint).
  auto turn = [&](int j, const Mat3& delta) {
    const int p = target.joints[size_t(j)].parent;
    const Mat3 parent = p < 0 ? identity3() : pose.rotation[size_t(p)];
    local[size_t(j)] = mul(transpose(parent), mul(delta, pose.rotation[size_t(j)]));
    refresh(j);
  };
  auto actual = [&](int k) { return point_of(pose, plan.att[size_t(k)]); };
  // Where keypoint k should be: along the keypoints' bone direction, at the character's rest distance, from
  // where its mapped parent keypoint is now (anchors: their rest positions).
  auto desired = [&](int k) {
    const int a = plan.mapped_parent[size_t(k)];
    return a < 0 ? plan.rest_point[size_t(k)] : actual(a) + plan.rest_length[size_t(k)] * dir[size_t(k)];
  };

  for (int64_t t = 0; t < T; ++t) {
    const float* f = kp + t * J * 3;
    for (int k = 0; k < J; ++k) q[size_t(k)] = rotate(to_bvh, Vec3{f[k * 3], f[k * 3 + 1], f[k * 3 + 2]});
    for (int k = 0; k < J; ++k) {
      const int a = plan.mapped_parent[size_t(k)];
      if (plan.att[size_t(k)].joint < 0 || a < 0) continue;
      dir[size_t(k)] = normalized(q[size_t(k)] - q[size_t(a)], normalized(plan.rest_point[size_t(k)] - plan.rest_point[size_t(a)]));
    }
    std::fill(local.begin(), local.end(), identity3());
    pose = plan.rest;
    for (int s = 0; s < std::max(1, opt.sweeps); ++s) {
      for (int j = 0; j < N; ++j) {
        const auto& tg = plan.targets[size_t(j)];
        if (tg.empty() || !plan.can_rotate[size_t(j)]) continue;
        const Vec3 pj = pose.position[size_t(j)];
        const int n = int(tg.size());
        if (plan.orient_fit[size_t(j)]) {
          // Rigid points on one joint (a face): their orientation, from the shape the keypoints give them.
          Vec3 c_cur{0, 0, 0}, c_want{0, 0, 0};
          std::vector<Vec3> from, to;
          for (int k : tg) {
            const int a = plan.mapped_parent[size_t(k)];
            const bool in_group = a >= 0 && std::find(tg.begin(), tg.end(), a) != tg.end();
            shape[size_t(k)] = in_group ? shape[size_t(a)] + plan.rest_length[size_t(k)] * dir[size_t(k)] : desired(k);
            from.push_back(actual(k));
            to.push_back(shape[size_t(k)]);
            c_cur = c_cur + from.back();
            c_want = c_want + to.back();
          }
          for (int i = 0; i < n; ++i) {
            from[size_t(i)] = from[size_t(i)] - (1.0 / n) * c_cur;
            to[size_t(i)] = to[size_t(i)] - (1.0 / n) * c_want;
          }
          turn(j, best_rotation(from.data(), to.data(), n));
          continue;
        }
        // Aim the first target along its bone: the point of that bone's ray (from the target's mapped parent
        // as posed now) at the target's present distance from this joint; the closest point of the ray when
        // the joint cannot reach it.
        const int k0 = tg[0], a0 = plan.mapped_parent[size_t(k0)];
        const Vec3 cur = actual(k0) - pj;
        const double r = norm(cur);
        if (r < 1e-9) continue;
        Vec3 x = plan.rest_point[size_t(k0)];
        if (a0 >= 0) {
          const Vec3 start = actual(a0), d = dir[size_t(k0)], w = start - pj;
          const double b = dot(w, d), disc = b * b - (dot(w, w) - r * r);
          double sbest = std::max(0.0, -b);
          if (disc >= 0) {
            const double s1 = -b + std::sqrt(disc), s0 = -b - std::sqrt(disc);
            sbest = s1;
            if (s0 >= 0 && norm(start + s0 * d - actual(k0)) < norm(start + s1 * d - actual(k0))) sbest = s0;
          }
          x = start + sbest * d;
        }
        const Vec3 aim = x - pj;
        if (norm(aim) < 1e-9) continue;
        turn(j, rotation_between(normalized(cur), normalized(aim)));
        if (n > 1) {
          // The twist about that direction that best fits the other targets.
          std::vector<Vec3> from, to;
          for (int i = 1; i < n; ++i) {
            from.push_back(actual(tg[size_t(i)]) - pj);
            to.push_back(desired(tg[size_t(i)]) - pj);
          }
          const Vec3 axis = normalized(aim);
          turn(j, axis_angle(axis, best_twist(axis, from.data(), to.data(), n - 1)));
        }
      }
    }
    for (const auto& bone : sk.bones) {
      const Attachment &a = plan.att[size_t(bone.parent)], &b = plan.att[size_t(bone.child)];
      if (a.joint < 0 || b.joint < 0) continue;
      const Vec3 want = q[size_t(bone.child)] - q[size_t(bone.parent)];
      if (norm(want) < 1e-9) continue;
      const double c = dot(normalized(point_of(pose, b) - point_of(pose, a)), normalized(want));
      cos_sum += c;
      cos_min = std::min(cos_min, c);
      ++cos_n;
    }
    pose_to_channels(target, local, root_pos, out.data() + size_t(t) * size_t(target.n_channels));
  }
  if (stats) {
    stats->frames = T;
    stats->solved_joints = 0;
    for (int j = 0; j < N; ++j) stats->solved_joints += !plan.targets[size_t(j)].empty() && plan.can_rotate[size_t(j)];
    stats->rest_joints = N - stats->solved_joints;
    stats->mean_cos = cos_n ? cos_sum / double(cos_n) : 1.0;
    stats->min_cos = cos_min;
  }
  return out;
}

}  // namespace ha2g::motion
