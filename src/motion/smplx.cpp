// SMPL-X reading and forward kinematics (see smplx.h).
#include "motion/smplx.h"

#include <cmath>
#include <cstring>

#include "common/error.h"
#include "io/npz.h"
#include "motion/keypoints.h"
#include "motion/smplx_tables.h"

namespace ha2g::motion {
namespace {

// Our estimate of the top of the head in the head frame (metres): TED Gesture's "head" keypoint.
constexpr Vec3 kHeadTop{0.0, 0.17, 0.03};
// SMPL-X vertices of the face landmarks ExPose reports (nose, right eye, left eye, right ear, left ear).
constexpr int kLandmarkVertices[5] = {9120, 9929, 9448, 616, 6};

std::vector<float> floats(const torch::Tensor& t) {
  torch::Tensor c = t.to(torch::kFloat32).contiguous();
  return std::vector<float>(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
}

void check_values(const std::vector<float>& v, double bound, const std::string& where) {
  for (float x : v) {
    require(std::isfinite(x), where, "contains NaN or Inf");
    require(std::fabs(x) <= bound, where, "holds a value out of range (|x| > " + std::to_string(int(bound)) + ")");
  }
}

torch::Tensor float_array(const NpzReader& z, const std::string& name) {
  torch::Tensor t = z.array(name);
  require(t.is_floating_point(), z.source() + ": '" + name + "'", "must be a float array");
  return t;
}

// Index of a keypoint name in SMPL-X's joints (≥ 0) or its landmarks (−1 − landmark index).
int smplx_source(const std::string& name) {
  if (name == "spine") return 9;
  static const char* landmarks[kSmplxLandmarks] = {"nose", "right_eye", "left_eye", "right_ear", "left_ear", "head"};
  for (int i = 0; i < kSmplxLandmarks; ++i)
    if (name == landmarks[i]) return -1 - i;
  for (int j = 0; j < kSmplxJoints; ++j)
    if (name == tables::smplx_joint_names[j]) return j;
  fail("smplx", "no SMPL-X source for keypoint '" + name + "'");
}

}  // namespace

const SmplxSkeleton& smplx_rest_skeleton() {
  static const SmplxSkeleton s = [] {
    SmplxSkeleton k;
    for (int j = 0; j < kSmplxJoints; ++j) {
      k.parents[size_t(j)] = tables::smplx_parents[j];
      for (int c = 0; c < 3; ++c) k.offsets[size_t(j)][size_t(c)] = tables::smplx_rest_offsets[j][c];
    }
    for (int i = 0; i < 5; ++i)
      for (int c = 0; c < 3; ++c) k.landmarks[size_t(i)][size_t(c)] = tables::smplx_rest_landmarks[i][c];
    k.landmarks[5] = kHeadTop;
    k.origin = "built-in rest skeleton (smplx_rest_skeleton.json)";
    return k;
  }();
  return s;
}

SmplxSkeleton smplx_skeleton_from_model(const std::string& path, const std::vector<float>& betas) {
  NpzReader z = NpzReader::open(path);
  auto v_template = float_array(z, "v_template").to(torch::kFloat64);
  auto shapedirs = float_array(z, "shapedirs").to(torch::kFloat64);
  auto regressor = float_array(z, "J_regressor").to(torch::kFloat64);
  const int64_t V = v_template.dim() == 2 ? v_template.size(0) : -1;
  require(V > kLandmarkVertices[1] && V <= 200000 && v_template.size(1) == 3, path,
          "'v_template' must be (V, 3) with the SMPL-X topology (10475 vertices), got " + shape_str(v_template.sizes().vec()));
  require(shapedirs.dim() == 3 && shapedirs.size(0) == V && shapedirs.size(1) == 3 && shapedirs.size(2) >= 1 &&
              shapedirs.size(2) <= 1000,
          path, "'shapedirs' must be (V, 3, K), got " + shape_str(shapedirs.sizes().vec()));
  require(regressor.dim() == 2 && regressor.size(0) == kSmplxJoints && regressor.size(1) == V, path,
          "'J_regressor' must be (55, V), got " + shape_str(regressor.sizes().vec()));
  require(torch::isfinite(v_template).all().item<bool>() && torch::isfinite(shapedirs).all().item<bool>() &&
              torch::isfinite(regressor).all().item<bool>(),
          path, "the model holds NaN or Inf");
  SmplxSkeleton s;
  // kintree_table row 0 holds the parents (the root's is a huge or negative number); it must be SMPL-X's tree.
  if (z.has("kintree_table")) {
    auto kt = z.array("kintree_table").to(torch::kInt64).contiguous();
    require(kt.dim() == 2 && kt.size(0) == 2 && kt.size(1) == kSmplxJoints, path,
            "'kintree_table' must be (2, 55), got " + shape_str(kt.sizes().vec()));
    for (int j = 1; j < kSmplxJoints; ++j)
      require(kt[0][j].item<int64_t>() == tables::smplx_parents[j] && kt[1][j].item<int64_t>() == j, path,
              "'kintree_table' is not SMPL-X's kinematic tree (joint " + std::to_string(j) + ")");
  }
  const int64_t K = shapedirs.size(2);
  const int64_t n_shape = K == 400 ? 300 : K == 20 ? 10 : K;
  const int64_t nb = std::min<int64_t>(n_shape, int64_t(betas.size()));
  torch::Tensor v = v_template.clone();
  if (nb > 0) {
    auto b = torch::tensor(std::vector<double>(betas.begin(), betas.begin() + nb), torch::kFloat64);
    v += torch::matmul(shapedirs.narrow(2, 0, nb), b);
  }
  auto J = torch::matmul(regressor, v).contiguous();  // (55, 3)
  const double* jp = J.data_ptr<double>();
  for (int j = 0; j < kSmplxJoints; ++j) {
    const int p = tables::smplx_parents[j];
    s.parents[size_t(j)] = p;
    for (int c = 0; c < 3; ++c) s.offsets[size_t(j)][size_t(c)] = p < 0 ? 0.0 : jp[j * 3 + c] - jp[p * 3 + c];
  }
  auto vc = v.contiguous();
  const double* vp = vc.data_ptr<double>();
  for (int i = 0; i < 5; ++i)
    for (int c = 0; c < 3; ++c) s.landmarks[size_t(i)][size_t(c)] = vp[kLandmarkVertices[i] * 3 + c] - jp[15 * 3 + c];
  s.landmarks[5] = kHeadTop;
  s.origin = path + " (" + std::to_string(nb) + " betas)";
  return s;
}

SmplxMotion read_smplx_npz(const std::string& path) { return parse_smplx_npz(NpzReader::open(path)); }

SmplxMotion parse_smplx_npz(const NpzReader& z) {
  const std::string& path = z.source();
  SmplxMotion m;
  require(z.has("poses"), path, "no 'poses' array: not an SMPL-X motion .npz (BEAT2/EMAGE/AMASS layout)");
  auto poses = float_array(z, "poses");
  require(poses.dim() == 2 && poses.size(1) == 3 * kSmplxJoints, path,
          "'poses' must be (T, 165) axis-angle for the 55 SMPL-X joints, got " + shape_str(poses.sizes().vec()) +
              (poses.dim() == 2 && poses.size(1) == 156 ? " (156 = SMPL-H: not supported)" : ""));
  m.n_frames = poses.size(0);
  require(m.n_frames > 0 && m.n_frames <= (int64_t(1) << 24), path, "'poses' must have 1..16M frames");
  m.poses = floats(poses);
  check_values(m.poses, 100.0, path + ": 'poses'");
  if (z.has("trans")) {
    auto trans = float_array(z, "trans");
    require(trans.dim() == 2 && trans.size(0) == m.n_frames && trans.size(1) == 3, path,
            "'trans' must be (" + std::to_string(m.n_frames) + ", 3) like 'poses', got " + shape_str(trans.sizes().vec()));
    m.trans = floats(trans);
    check_values(m.trans, 1e4, path + ": 'trans'");
  } else {
    m.trans.assign(size_t(m.n_frames * 3), 0.0f);
  }
  if (z.has("betas")) {
    auto b = float_array(z, "betas");
    require(b.dim() == 1 || (b.dim() == 2 && b.size(0) >= 1), path, "'betas' must be (N,)");
    if (b.dim() == 2) b = b[0];
    require(b.numel() <= 4096, path, "'betas' has too many values");
    m.betas = floats(b);
    check_values(m.betas, 1e3, path + ": 'betas'");
  }
  for (const char* key : {"mocap_frame_rate", "mocap_framerate"}) {
    if (!z.has(key)) continue;
    auto r = z.array(key);
    require(r.numel() == 1, path, std::string("'") + key + "' must be one number");
    m.fps = r.to(torch::kFloat64).reshape({-1})[0].item<double>();
    require(std::isfinite(m.fps) && m.fps > 0 && m.fps <= 1000, path, std::string("'") + key + "' must be in (0, 1000]");
    break;
  }
  m.gender = z.text("gender");
  m.model = z.text("model");
  return m;
}

SmplxWorld parse_smplx_world(const std::string& s) {
  if (s == "y_up" || s == "y-up") return SmplxWorld::y_up;
  if (s == "camera") return SmplxWorld::camera;
  fail("--smplx-world", "expected y_up or camera, got '" + s + "'");
}

std::vector<float> smplx_to_keypoints(const SmplxMotion& m, const SmplxSkeleton& s, const Skeleton& sk, SmplxWorld world) {
  std::vector<int> src;
  for (const auto& n : sk.joint_names) src.push_back(smplx_source(n));
  const int64_t T = m.n_frames, J = sk.n_joints;
  std::vector<float> out(size_t(T * J * 3));
  const Mat3 flip{{{1, 0, 0}, {0, -1, 0}, {0, 0, -1}}};
  std::array<Mat3, kSmplxJoints> R;
  std::array<Vec3, kSmplxJoints> P;
  for (int64_t t = 0; t < T; ++t) {
    const float* pose = m.poses.data() + t * 3 * kSmplxJoints;
    const float* tr = m.trans.data() + t * 3;
    for (int j = 0; j < kSmplxJoints; ++j) {
      const Mat3 local = rotation_vector({pose[3 * j], pose[3 * j + 1], pose[3 * j + 2]});
      const int p = s.parents[size_t(j)];
      if (p < 0) {
        const Vec3 root{tr[0], tr[1], tr[2]};
        R[0] = world == SmplxWorld::y_up ? mul(flip, local) : local;
        P[0] = world == SmplxWorld::y_up ? rotate(flip, root) : root;
      } else {
        R[size_t(j)] = mul(R[size_t(p)], local);
        P[size_t(j)] = P[size_t(p)] + rotate(R[size_t(p)], s.offsets[size_t(j)]);
      }
    }
    float* o = out.data() + t * J * 3;
    for (int64_t k = 0; k < J; ++k) {
      const int i = src[size_t(k)];
      const Vec3 p = i >= 0 ? P[size_t(i)] : P[15] + rotate(R[15], s.landmarks[size_t(-1 - i)]);
      for (int c = 0; c < 3; ++c) o[k * 3 + c] = float(p[size_t(c)]);
    }
  }
  transform_keypoints(out, camera_to_dataset(sk), 1.0);
  return out;
}

}  // namespace ha2g::motion
