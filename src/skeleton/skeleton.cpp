// Skeleton definitions and pose conversions (see skeleton.h; numbers from skeleton/tables.cpp).
#include "skeleton/skeleton.h"

#include <cmath>

#include "common/error.h"
#include "skeleton/tables.h"

namespace ha2g {
namespace {

Skeleton from_table(const std::string& name, const tables::SkeletonTable& t, std::vector<std::string> joints) {
  Skeleton s;
  s.name = name;
  s.joint_names = std::move(joints);
  s.n_joints = int(s.joint_names.size());
  for (int i = 0; i < t.n_bones; ++i) s.bones.push_back({t.bones[i].parent, t.bones[i].child, t.bones[i].length});
  for (int l = 0; l < t.n_levels; ++l) s.level_bones.emplace_back(t.levels[l].bones, t.levels[l].bones + t.levels[l].n);
  s.mean_dir_vec.assign(t.mean_dir_vec, t.mean_dir_vec + t.mean_dir_vec_len);
  s.mean_pose.assign(t.mean_pose, t.mean_pose + t.mean_pose_len);
  for (int i = 0; i < t.n_angle_pairs; ++i) s.angle_pairs.push_back({t.angle_pairs[i][0], t.angle_pairs[i][1]});
  s.avg_angle.assign(t.avg_angle, t.avg_angle + t.n_angle_pairs);
  s.var_angle.assign(t.var_angle, t.var_angle + t.n_angle_pairs);
  s.change_angle.assign(t.change_angle, t.change_angle + t.n_angle_pairs);
  return s;
}

std::vector<std::string> expressive_joint_names() {
  std::vector<std::string> n = {"spine", "neck", "left_shoulder", "right_shoulder", "left_elbow", "right_elbow",
                                "left_wrist", "right_wrist"};
  for (const char* side : {"left", "right"})
    for (const char* finger : {"index", "middle", "pinky", "ring", "thumb"})
      for (int k = 1; k <= 3; ++k) n.push_back(std::string(side) + "_" + finger + std::to_string(k));
  for (const char* f : {"nose", "right_eye", "left_eye", "right_ear", "left_ear"}) n.push_back(f);
  return n;
}

}  // namespace

std::vector<int64_t> Skeleton::level_columns(int level) const {
  std::vector<int64_t> cols;
  for (int b : level_bones.at(size_t(level)))
    for (int k = 0; k < 3; ++k) cols.push_back(3 * b + k);
  return cols;
}

torch::Tensor Skeleton::mean_dir_vec_tensor() const {
  return torch::tensor(mean_dir_vec, torch::kFloat64).to(torch::kFloat32);
}

torch::Tensor Skeleton::mean_pose_tensor() const {
  return torch::tensor(mean_pose, torch::kFloat64).to(torch::kFloat32).reshape({n_joints, 3});
}

const Skeleton& ted_expressive() {
  static const Skeleton s = [] {
    Skeleton k = from_table("ted_expressive", tables::ted_expressive, expressive_joint_names());
    k.has_palms = true;
    k.left_palm = {11, 17};
    k.right_palm = {28, 34};
    k.face_bones = {37, 38, 39, 40, 41};
    k.wrist_joints[0] = 6;
    k.wrist_joints[1] = 7;
    return k;
  }();
  return s;
}

const Skeleton& ted_gesture() {
  static const Skeleton s = [] {
    Skeleton k = from_table("ted_gesture", tables::ted_gesture,
                            {"spine", "neck", "nose", "head", "left_shoulder", "left_elbow", "left_wrist",
                             "right_shoulder", "right_elbow", "right_wrist"});
    k.wrist_joints[0] = 6;
    k.wrist_joints[1] = 9;
    return k;
  }();
  return s;
}

const Skeleton& skeleton_by_name(const std::string& name) {
  if (name == "ted_expressive" || name == "expressive") return ted_expressive();
  if (name == "ted_gesture" || name == "gesture") return ted_gesture();
  fail("skeleton", "unknown skeleton '" + name + "' (expected ted_expressive or ted_gesture)");
}

const Skeleton& skeleton_for_pose_dim(int64_t d) {
  if (d == ted_expressive().pose_dim()) return ted_expressive();
  if (d == ted_gesture().pose_dim()) return ted_gesture();
  fail("skeleton", "no skeleton has pose dim " + std::to_string(d) + " (expected 126 or 27)");
}

const Skeleton& skeleton_for_joints(int64_t j) {
  if (j == ted_expressive().n_joints) return ted_expressive();
  if (j == ted_gesture().n_joints) return ted_gesture();
  fail("skeleton", "no skeleton has " + std::to_string(j) + " joints (expected 43 or 10)");
}

torch::Tensor keypoints_to_dir_vec(const torch::Tensor& kp0, const Skeleton& sk) {
  torch::Tensor kp = kp0;
  if (kp.dim() >= 1 && kp.size(-1) == 3 * sk.n_joints && !(kp.dim() >= 2 && kp.size(-2) == sk.n_joints && kp.size(-1) == 3)) {
    auto s = kp.sizes().vec();
    s.back() = sk.n_joints;
    s.push_back(3);
    kp = kp.reshape(s);
  }
  TORCH_CHECK(kp.dim() >= 2 && kp.size(-2) == sk.n_joints && kp.size(-1) == 3, "keypoints_to_dir_vec: expected (...,",
              sk.n_joints, ",3), got ", kp.sizes());
  std::vector<int64_t> parents, children;
  for (const auto& b : sk.bones) {
    parents.push_back(b.parent);
    children.push_back(b.child);
  }
  auto p = kp.index_select(-2, torch::tensor(parents, torch::kInt64).to(kp.device()));
  auto c = kp.index_select(-2, torch::tensor(children, torch::kInt64).to(kp.device()));
  auto d = c - p;
  // F.normalize: v / max(‖v‖, eps)
  return d / d.norm(2, -1, true).clamp_min(1e-12);
}

torch::Tensor dir_vec_to_keypoints(const torch::Tensor& dv0, const Skeleton& sk) {
  torch::Tensor dv = dv0;
  if (dv.size(-1) == sk.pose_dim() && !(dv.dim() >= 2 && dv.size(-2) == sk.n_bones() && dv.size(-1) == 3)) {
    auto s = dv.sizes().vec();
    s.back() = sk.n_bones();
    s.push_back(3);
    dv = dv.reshape(s);
  }
  TORCH_CHECK(dv.dim() >= 2 && dv.size(-2) == sk.n_bones() && dv.size(-1) == 3, "dir_vec_to_keypoints: expected (...,",
              sk.n_bones(), ",3), got ", dv.sizes());
  auto shape = dv.sizes().vec();
  shape[shape.size() - 2] = sk.n_joints;
  std::vector<torch::Tensor> joints(size_t(sk.n_joints));
  auto zero = torch::zeros_like(dv.select(-2, 0));
  joints[0] = zero;
  for (int j = 0; j < sk.n_bones(); ++j) {
    const auto& b = sk.bones[size_t(j)];
    TORCH_CHECK(joints[size_t(b.parent)].defined(), "bone table not in topological order");
    joints[size_t(b.child)] = joints[size_t(b.parent)] + float(b.length) * dv.select(-2, j);
  }
  for (auto& j : joints)
    if (!j.defined()) j = zero;
  return torch::stack(joints, -2);
}

torch::Tensor normalize_dir_vec(const torch::Tensor& dv, const Skeleton& sk) {
  auto m = torch::tensor(sk.mean_dir_vec, torch::kFloat64).to(dv.device());
  if (dv.size(-1) == 3) m = m.reshape({sk.n_bones(), 3});
  return (dv.to(torch::kFloat64) - m).to(dv.scalar_type());
}

torch::Tensor denormalize_dir_vec(const torch::Tensor& nv, const Skeleton& sk) {
  auto m = sk.mean_dir_vec_tensor().to(nv.device()).to(nv.scalar_type());
  if (nv.size(-1) == 3) m = m.reshape({sk.n_bones(), 3});
  return nv + m;
}

torch::Tensor level_slice(const torch::Tensor& v, const Skeleton& sk, int level) {
  TORCH_CHECK(v.size(-1) == sk.pose_dim(), "level_slice: expected last dim ", sk.pose_dim(), ", got ", v.size(-1));
  auto idx = torch::tensor(sk.level_columns(level), torch::kInt64).to(v.device());
  return v.index_select(-1, idx);
}

torch::Tensor angle_vectors(const torch::Tensor& dv0, const Skeleton& sk) {
  auto s = dv0.sizes().vec();
  TORCH_CHECK(s.back() == sk.pose_dim(), "angle_vectors: expected last dim ", sk.pose_dim(), ", got ", s.back());
  s.back() = sk.n_bones();
  s.push_back(3);
  auto v = dv0.reshape(s);
  if (sk.has_palms) {
    auto lp = torch::cross(v.select(-2, sk.left_palm.first), v.select(-2, sk.left_palm.second), -1);
    auto rp = torch::cross(v.select(-2, sk.right_palm.first), v.select(-2, sk.right_palm.second), -1);
    v = torch::cat({v, lp.unsqueeze(-2), rp.unsqueeze(-2)}, -2);
  }
  return v / v.norm(2, -1, true).clamp_min(1e-12);
}

torch::Tensor joint_angles(const torch::Tensor& dv, const Skeleton& sk, double clamp_eps) {
  auto v = angle_vectors(dv, sk);
  std::vector<int64_t> a, b;
  for (auto [i, j] : sk.angle_pairs) {
    a.push_back(i);
    b.push_back(j);
  }
  auto va = v.index_select(-2, torch::tensor(a, torch::kInt64).to(v.device()));
  auto vb = v.index_select(-2, torch::tensor(b, torch::kInt64).to(v.device()));
  auto dot = (va * vb).sum(-1);
  double c = 1.0 - clamp_eps;
  return torch::acos(dot.clamp(-c, c)) / M_PI;
}

torch::Tensor resample_pose_seq(const torch::Tensor& poses, double duration_s, double fps) {
  const int64_t n = poses.size(0);
  require(n >= 2, "resample", "need at least 2 frames to resample, got " + std::to_string(n));
  require(duration_s > 0 && std::isfinite(duration_s), "resample", "duration must be positive");
  const double step = double(n) / (duration_s * fps);
  const int64_t m = int64_t(std::ceil(double(n) / step));
  auto y = poses.to(torch::kFloat64).reshape({n, -1});
  std::vector<int64_t> lo(static_cast<size_t>(m)), hi(static_cast<size_t>(m));
  std::vector<double> frac(static_cast<size_t>(m));
  for (int64_t i = 0; i < m; ++i) {
    double x = double(i) * step;
    int64_t idx = int64_t(std::ceil(x));
    idx = std::clamp<int64_t>(idx, 1, n - 1);
    lo[size_t(i)] = idx - 1;
    hi[size_t(i)] = idx;
    frac[size_t(i)] = x - double(idx - 1);
  }
  auto ylo = y.index_select(0, torch::tensor(lo));
  auto yhi = y.index_select(0, torch::tensor(hi));
  // scipy: slope = (y_hi − y_lo) / (x_hi − x_lo); y = slope·(x − x_lo) + y_lo; y differences in the input dtype.
  auto diff = (poses.reshape({n, -1}).index_select(0, torch::tensor(hi)) - poses.reshape({n, -1}).index_select(0, torch::tensor(lo)))
                  .to(torch::kFloat64);
  auto out = diff * torch::tensor(frac, torch::kFloat64).unsqueeze(1) + ylo;
  (void)yhi;
  auto shape = poses.sizes().vec();
  shape[0] = m;
  return out.reshape(shape).to(poses.scalar_type());
}

int64_t round_half_even(double x) { return int64_t(std::nearbyint(x)); }

}  // namespace ha2g
