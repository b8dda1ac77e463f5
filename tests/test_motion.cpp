// Tests of src/motion (and io/npz): rotations, the BVH reader/writer and FK, joint maps, SMPL-X FK on the
// shared BEAT2 sample, the ZEGGS round trips, retargeting generated gestures onto ZEGGS, bad input, and
// `ha2g motion` / `dataset build --from beat2` / `train` end to end.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "app/motion_convert.h"
#include "common/error.h"
#include "data/beat2.h"
#include "io/npy.h"
#include "io/npz.h"
#include "io/zip_writer.h"
#include "model/config.h"
#include "motion/bvh.h"
#include "motion/convert.h"
#include "motion/joint_map.h"
#include "motion/keypoints.h"
#include "motion/retarget.h"
#include "motion/rotation.h"
#include "motion/smplx.h"
#include "render/motion.h"
#include "testing.h"

namespace fs = std::filesystem;
using namespace ha2g;
using namespace ha2g::motion;
using ha2g::test::binary_dir;
using ha2g::test::run;
using ha2g::test::shared_dir;
using ha2g::test::temp_dir;

namespace {

const char* kZeggs = "data/motion/zeggs_067_Speech_2_x_1_0.bvh";
const char* kBeat2 = "data/motion/beat2_2_scott_0_1_1_first4s.npz";

std::string exe() { return binary_dir() + "/ha2g"; }
std::string shared(const std::string& rel) { return shared_dir() + "/" + rel; }

double max_abs_diff(const Mat3& a, const Mat3& b) {
  double m = 0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m = std::max(m, std::fabs(a[i][j] - b[i][j]));
  return m;
}

// Per-frame, per-bone cosines between the bone directions of two keypoint sequences (T, J, 3).
torch::Tensor bone_cosines(const torch::Tensor& a, const torch::Tensor& b, const Skeleton& sk) {
  auto da = keypoints_to_dir_vec(a.to(torch::kFloat64), sk).reshape({a.size(0), sk.n_bones(), 3});
  auto db = keypoints_to_dir_vec(b.to(torch::kFloat64), sk).reshape({b.size(0), sk.n_bones(), 3});
  return (da * db).sum(-1);  // (T, B)
}

torch::Tensor as_tensor(const std::vector<float>& v, int64_t T, int64_t J) {
  return torch::from_blob(const_cast<float*>(v.data()), {T, J, 3}, torch::kFloat32).clone();
}

// An .npz in memory, stored or deflated.
std::string make_npz(const std::vector<std::pair<std::string, std::string>>& members, bool deflate = false) {
  return zip_archive(members, deflate);
}

// An .npy with a hand-written header (string and object dtypes our writer does not produce).
std::string raw_npy(const std::string& descr, const std::string& shape, const std::string& data) {
  std::string h = "{'descr': '" + descr + "', 'fortran_order': False, 'shape': " + shape + ", }";
  while ((10 + h.size() + 1) % 64) h.push_back(' ');
  h.push_back('\n');
  std::string out("\x93NUMPY\x01\x00", 8);
  out.push_back(char(h.size() & 0xff));
  out.push_back(char(h.size() >> 8));
  return out + h + data;
}

void write(const std::string& path, const std::string& bytes) {
  std::ofstream o(path, std::ios::binary);
  o.write(bytes.data(), std::streamsize(bytes.size()));
}

std::string slurp(const std::string& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// A small hierarchy exercising the grammar: 6-channel root, per-joint Euler orders, a joint with no
// channels, end sites.
const char* kSmallBvh = R"(HIERARCHY
ROOT Hips
{
  OFFSET 0 90 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Chest
  {
    OFFSET 0 20 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    JOINT Head
    {
      OFFSET 0 30 5
      CHANNELS 3 Yrotation Zrotation Xrotation
      End Site
      {
        OFFSET 0 10 0
      }
    }
  }
  JOINT Fixed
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

// ---------------------------------------------------------------------------------------------- rotations

TEST(MotionRotation, EulerRoundTripEveryOrderAndGimbalLock) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-179, 179), mid(-89, 89);
  for (const char* name : {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}) {
    EulerOrder o;
    ASSERT_TRUE(parse_euler_order(name, o));
    EXPECT_EQ(o.name(), name);
    for (int i = 0; i < 200; ++i) {
      const Vec3 a{u(rng), mid(rng), u(rng)};
      const Mat3 m = euler_to_matrix(o, a);
      const Vec3 b = matrix_to_euler(o, m);
      EXPECT_LT(max_abs_diff(euler_to_matrix(o, b), m), 1e-9) << name;
      EXPECT_NEAR(a[1], b[1], 1e-7) << name;
    }
    for (double lock : {90.0, -90.0}) {
      const Mat3 m = euler_to_matrix(o, {30, lock, -20});
      EXPECT_LT(max_abs_diff(euler_to_matrix(o, matrix_to_euler(o, m)), m), 1e-6) << name << " at " << lock;
    }
  }
  EulerOrder bad;
  EXPECT_FALSE(parse_euler_order("XXY", bad));
  EXPECT_FALSE(parse_euler_order("XY", bad));
}

TEST(MotionRotation, BetweenAndTwist) {
  const Vec3 a = normalized({1, 2, 3}), b = normalized({-2, 0.5, 1});
  const Mat3 r = rotation_between(a, b);
  const Vec3 rb = rotate(r, a);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(rb[size_t(k)], b[size_t(k)], 1e-12);
  EXPECT_NEAR(rotation_angle(r), std::acos(dot(a, b)), 1e-12);  // the smallest rotation
  const Mat3 flip = rotation_between(a, -1.0 * a);
  EXPECT_NEAR(dot(rotate(flip, a), a), -1, 1e-12);
  // best_twist recovers a rotation about the axis from point pairs.
  const Vec3 axis = normalized({0.3, -1, 0.2});
  const Mat3 tw = axis_angle(axis, 0.7);
  std::vector<Vec3> from = {{1, 0, 0}, {0, 0, 1}, {0.5, 0.5, -0.2}}, to;
  for (const auto& f : from) to.push_back(rotate(tw, f));
  EXPECT_NEAR(best_twist(axis, from.data(), to.data(), 3), 0.7, 1e-12);
}

// ---------------------------------------------------------------------------------------------- BVH

TEST(MotionBvh, ParsesAnyHierarchyAndComputesFk) {
  BvhClip c = parse_bvh_string(kSmallBvh, "small.bvh");
  ASSERT_EQ(c.skeleton.joints.size(), 4u);
  EXPECT_EQ(c.skeleton.n_channels, 12);
  EXPECT_EQ(c.n_frames, 2);
  EXPECT_TRUE(c.header_consistent());
  EXPECT_NEAR(c.frame_time, 0.0333333, 1e-12);
  EXPECT_EQ(c.skeleton.joints[2].rotation_order().name(), "YZX");
  EXPECT_TRUE(c.skeleton.joints[2].has_end_site);
  EXPECT_EQ(c.skeleton.joints[3].channels.size(), 0u);
  EXPECT_EQ(c.skeleton.find("Head"), 2);
  // Frame 0 by hand: the root at its position channels, rotations in channel order.
  const Pose p = forward_kinematics(c.skeleton, c.frame(0));
  EulerOrder zxy, xyz, yzx;
  parse_euler_order("ZXY", zxy);
  parse_euler_order("XYZ", xyz);
  parse_euler_order("YZX", yzx);
  const Mat3 r0 = euler_to_matrix(zxy, {10, 20, 30}), r1 = mul(r0, euler_to_matrix(xyz, {5, -15, 25}));
  const Vec3 head = Vec3{1, 90, 2} + rotate(r0, {0, 20, 0}) + rotate(r1, {0, 30, 5});
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(p.position[2][size_t(k)], head[size_t(k)], 1e-4);
  EXPECT_LT(max_abs_diff(p.rotation[2], mul(r1, euler_to_matrix(yzx, {40, -50, 60}))), 1e-5);
  // The rest pose: offsets only.
  const Pose rest = forward_kinematics(c.skeleton, nullptr);
  EXPECT_NEAR(rest.position[2][1], 140, 1e-12);
  // Written and read back: same hierarchy and values.
  std::ostringstream os;
  write_bvh(os, c.skeleton, c.values.data(), c.n_frames, c.frame_time);
  BvhClip d = parse_bvh_string(os.str(), "again.bvh");
  ASSERT_EQ(d.skeleton.joints.size(), 4u);
  EXPECT_EQ(d.skeleton.n_channels, 12);
  for (size_t i = 0; i < c.values.size(); ++i) EXPECT_NEAR(d.values[i], c.values[i], 1e-5);
  EXPECT_TRUE(d.skeleton.joints[3].has_end_site);
  EXPECT_NEAR(d.skeleton.joints[3].end_site[1], -40, 1e-12);
}

TEST(MotionBvh, CountsMotionLinesWhenTheHeaderLies) {
  std::string text = kSmallBvh;
  text.replace(text.find("Frames: 2"), 9, "Frames: 7669");
  BvhClip c = parse_bvh_string(text, "lying.bvh");
  EXPECT_EQ(c.n_frames, 2);
  EXPECT_EQ(c.declared_frames, 7669);
  EXPECT_FALSE(c.header_consistent());
}

TEST(MotionBvh, BadInputIsOneClearError) {
  auto expect_error = [](std::string text, const std::string& needle, BvhLimits lim = {}) {
    try {
      parse_bvh_string(text, "bad.bvh", lim);
      ADD_FAILURE() << "accepted: " << needle;
    } catch (const Error& e) {
      const std::string w = e.what();
      EXPECT_NE(w.find(needle), std::string::npos) << w;
      EXPECT_EQ(w.find('\n'), std::string::npos) << w;
      EXPECT_EQ(w.rfind("bad.bvh", 0), 0u) << w;
    }
  };
  const std::string ok = kSmallBvh;
  auto edit = [&](const std::string& from, const std::string& to) {
    std::string t = ok;
    t.replace(t.find(from), from.size(), to);
    return t;
  };
  expect_error(edit("      End Site\n      {\n        OFFSET 0 10 0\n      }\n    }\n", "      End Site\n      {\n        OFFSET 0 10 0\n      }\n"),
               "missing '}'");
  expect_error(edit("CHANNELS 3 Xrotation Yrotation Zrotation", "CHANNELS 3 Xrotation Yrotation"), "declares 3 channels but lists 2");
  expect_error(edit("0 91 0 0 0 0 0 0 0 0 0 90", "0 91 0 0 0 0 0 0 0 0 0 90 7"), "more motion values than the 12 channels");
  expect_error(edit("0 91 0 0 0 0 0 0 0 0 0 90", "0 91 0 0 0 0 0 0 0 0 90"), "11 motion values");
  expect_error(edit("0 91 0 0 0 0 0 0 0 0 0 90", "0 91 0 nan 0 0 0 0 0 0 0 90"), "not finite");
  expect_error(edit("OFFSET 0 20 0", "OFFSET 0 inf 0"), "not finite");
  expect_error(edit("OFFSET 0 20 0", "OFFSET 0 x 0"), "not a number");
  expect_error(edit("CHANNELS 0", "CHANNELS 9"), "CHANNELS count must be 0..6");
  expect_error(edit("Zrotation Xrotation Yrotation", "Zrotation Zrotation Yrotation"), "twice");
  expect_error(edit("JOINT Fixed", "JOINT Chest"), "two joints are called 'Chest'");
  expect_error(edit("Frame Time: 0.0333333", "Frame Time: -1"), "Frame Time");
  expect_error(ok.substr(0, ok.find("MOTION")), "ends before MOTION");
  expect_error(ok.substr(0, ok.find("1 90 2")), "no motion lines");
  expect_error("HIERARCHY\n" + std::string(size_t(5) << 20, ' ') + "\nROOT x", "header is larger than 4 MiB");
  BvhLimits lim;
  lim.max_frames = 1;
  expect_error(ok, "more than 1 motion lines", lim);
  lim = {};
  lim.max_depth = 1;
  expect_error(ok, "nested deeper", lim);
  expect_error("PK\x03\x04 not a bvh", "not a BVH file");
}

// ---------------------------------------------------------------------------------------------- npz

TEST(MotionNpz, ReadsMembersAndRefusesPickles) {
  const std::string poses = serialize_npy(torch::zeros({3, 165}, torch::kFloat32));
  const std::string trans = serialize_npy(torch::zeros({3, 3}, torch::kFloat64));
  const std::string fps = serialize_npy(torch::tensor(30, torch::kInt32).reshape({}));
  std::string gender;
  for (char ch : std::string("neutral")) gender += std::string(1, ch) + std::string(3, '\0');
  for (bool deflate : {false, true}) {
    NpzReader z = NpzReader::from_memory(
        make_npz({{"poses.npy", poses}, {"trans.npy", trans}, {"mocap_frame_rate.npy", fps},
                  {"gender.npy", raw_npy("<U7", "()", gender)}},
                 deflate),
        "mem.npz");
    EXPECT_EQ(z.names(), (std::vector<std::string>{"poses", "trans", "mocap_frame_rate", "gender"}));
    EXPECT_EQ(z.array("poses").sizes().vec(), (std::vector<int64_t>{3, 165}));
    EXPECT_EQ(z.array("mocap_frame_rate").item<int>(), 30);
    EXPECT_EQ(z.text("gender"), "neutral");
    EXPECT_THROW(z.array("betas"), Error);
  }
  NpzReader p = NpzReader::from_memory(make_npz({{"obj.npy", raw_npy("|O", "(2,)", "\x80\x02N.")}}), "pickle.npz");
  try {
    p.array("obj");
    ADD_FAILURE() << "object array accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("pickled Python objects"), std::string::npos) << e.what();
  }
  // Unsigned index tables (SMPL-X's kintree_table) are widened to int64.
  std::string u4;
  for (uint32_t v : {4294967295u, 0u, 7u})
    for (int k = 0; k < 4; ++k) u4.push_back(char((v >> (8 * k)) & 0xff));
  NpzReader q = NpzReader::from_memory(make_npz({{"k.npy", raw_npy("<u4", "(3,)", u4)}}), "u4.npz");
  auto k = q.array("k");
  EXPECT_EQ(k[0].item<int64_t>(), 4294967295LL);
  EXPECT_EQ(k[2].item<int64_t>(), 7);
}

TEST(MotionNpz, SmplxFilesAreValidated) {
  const std::string d = temp_dir("motion_npz");
  auto npz_with = [&](const std::string& name, std::vector<std::pair<std::string, std::string>> m) {
    const std::string p = d + "/" + name;
    write(p, make_npz(m));
    return p;
  };
  auto expect_error = [](const std::string& path, const std::string& needle) {
    try {
      read_smplx_npz(path);
      ADD_FAILURE() << "accepted " << path;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  const std::string fps = serialize_npy(torch::tensor(30.0, torch::kFloat64).reshape({}));
  expect_error(npz_with("smplh.npz", {{"poses.npy", serialize_npy(torch::zeros({4, 156}))}}), "156 = SMPL-H");
  expect_error(npz_with("nan.npz", {{"poses.npy", serialize_npy(torch::full({4, 165}, NAN))}}), "NaN");
  expect_error(npz_with("trans.npz", {{"poses.npy", serialize_npy(torch::zeros({4, 165}))},
                                     {"trans.npy", serialize_npy(torch::zeros({5, 3}))}}),
               "'trans' must be (4, 3)");
  expect_error(npz_with("noposes.npz", {{"x.npy", serialize_npy(torch::zeros({2}))}}), "no 'poses'");
  expect_error(npz_with("pickled.npz", {{"poses.npy", raw_npy("|O", "(4,)", "\x80\x02N.")}}), "pickled");
  const std::string good = npz_with("good.npz", {{"poses.npy", serialize_npy(torch::zeros({4, 165}))},
                                                 {"mocap_frame_rate.npy", fps}});
  EXPECT_EQ(read_smplx_npz(good).fps, 30);
  // A truncated archive (its central directory cut off) and a truncated member.
  const std::string bytes = slurp(good);
  write(d + "/cut.npz", bytes.substr(0, bytes.size() / 2));
  expect_error(d + "/cut.npz", "cut.npz");
  std::string member_cut = bytes;
  member_cut.erase(200, 400);
  write(d + "/member.npz", member_cut);
  expect_error(d + "/member.npz", "member.npz");
}

TEST(MotionSmplx, ModelFileGivesTheRestSkeletonFromBetas) {
  // A synthetic model with SMPL-X's topology: joint j regressed from vertex j alone.
  const int64_t V = 10475;
  auto v_template = (torch::randn({V, 3}, torch::kFloat64) * 0.1).to(torch::kFloat32);
  auto shapedirs = torch::zeros({V, 3, 20}, torch::kFloat32);
  shapedirs.index_put_({torch::indexing::Slice(0, 55), 1, 0}, torch::linspace(0, 0.054, 55));  // beta 0 stretches y
  auto reg = torch::zeros({55, V}, torch::kFloat64);
  for (int j = 0; j < 55; ++j) reg[j][j] = 1;
  const auto& rest = smplx_rest_skeleton();
  auto kt = torch::zeros({2, 55}, torch::kInt64);
  for (int j = 0; j < 55; ++j) {
    kt[0][j] = rest.parents[size_t(j)];
    kt[1][j] = j;
  }
  const std::string d = temp_dir("motion_model");
  const std::string path = d + "/SMPLX_TEST.npz";
  write(path, make_npz({{"v_template.npy", serialize_npy(v_template)}, {"shapedirs.npy", serialize_npy(shapedirs)},
                        {"J_regressor.npy", serialize_npy(reg)}, {"kintree_table.npy", serialize_npy(kt)},
                        {"joint2num.npy", raw_npy("|O", "()", "\x80\x02}q\x00.")}},
                       true));
  const SmplxSkeleton s = smplx_skeleton_from_model(path, {2.0f, 5.0f});
  auto v = v_template.to(torch::kFloat64);
  for (int j = 1; j < 55; ++j) {
    const int p = rest.parents[size_t(j)];
    for (int c = 0; c < 3; ++c) {
      double want = v[j][c].item<double>() - v[p][c].item<double>();
      if (c == 1) want += 2.0 * 0.001 * double(j - p);  // 2 × (j − p) mm from beta 0; beta 1 has no direction
      EXPECT_NEAR(s.offsets[size_t(j)][size_t(c)], want, 1e-6) << j << " " << c;
    }
  }
  for (int c = 0; c < 3; ++c)
    EXPECT_NEAR(s.landmarks[0][size_t(c)], v[9120][c].item<double>() - v[15][c].item<double>() - (c == 1 ? 2 * 0.015 : 0), 1e-6);
  // A model whose tree is not SMPL-X's is refused.
  kt[0][5] = 3;
  write(d + "/bad.npz", make_npz({{"v_template.npy", serialize_npy(v_template)}, {"shapedirs.npy", serialize_npy(shapedirs)},
                                  {"J_regressor.npy", serialize_npy(reg)}, {"kintree_table.npy", serialize_npy(kt)}}));
  EXPECT_THROW(smplx_skeleton_from_model(d + "/bad.npz", {}), Error);
}

// The BEAT2 checks of issue #12: constant bone lengths, the neck ≈ 0.17 above the spine joint, and the first
// four bones (spine–neck, shoulders, left upper arm), averaged over the clip, within cos > 0.99 of the
// TED-Expressive mean direction vectors (an upright speaker in the same axes).
TEST(MotionSmplx, Beat2SampleGivesAnUprightTedExpressiveSpeaker) {
  HA2G_REQUIRE_SHARED(kBeat2);
  const SmplxMotion m = read_smplx_npz(shared(kBeat2));
  EXPECT_EQ(m.n_frames, 120);
  EXPECT_EQ(m.fps, 30);
  EXPECT_EQ(m.betas.size(), 300u);
  const Skeleton& sk = ted_expressive();
  auto kp = as_tensor(smplx_to_keypoints(m, smplx_rest_skeleton(), sk), m.n_frames, sk.n_joints).to(torch::kFloat64);
  // Every TED bone that is one rigid SMPL-X segment keeps its length to float precision. Three TED bones
  // span a joint between their ends (neck → shoulders through spine3 and the collar, neck → nose through the
  // head joint): those may change by a few centimetres as the collar and head turn.
  for (int b = 0; b < sk.n_bones(); ++b) {
    auto len = (kp.select(1, sk.bones[size_t(b)].child) - kp.select(1, sk.bones[size_t(b)].parent)).norm(2, -1);
    const bool spans_a_joint = b == 1 || b == 2 || b == 37;
    EXPECT_LT((len.max() - len.min()).item<double>(), spans_a_joint ? 0.04 : 1e-5) << "bone " << b;
  }
  auto up = -(kp.select(1, 1) - kp.select(1, 0)).select(1, 1).mean().item<double>();
  std::printf("BEAT2: neck %.4f m above the spine joint (mean over the clip)\n", up);
  EXPECT_NEAR(up, 0.17, 0.01);
  auto dirs = keypoints_to_dir_vec(kp, sk).reshape({m.n_frames, sk.n_bones(), 3});
  auto mean_dir = torch::tensor(sk.mean_dir_vec, torch::kFloat64).reshape({sk.n_bones(), 3});
  for (int b = 0; b < 4; ++b) {
    auto avg = torch::nn::functional::normalize(dirs.select(1, b).mean(0), torch::nn::functional::NormalizeFuncOptions().dim(0));
    auto ref = torch::nn::functional::normalize(mean_dir[b], torch::nn::functional::NormalizeFuncOptions().dim(0));
    const double c = (avg * ref).sum().item<double>();
    std::printf("BEAT2 bone %d: cos to mean_dir_vec %.4f\n", b, c);
    EXPECT_GT(c, 0.99) << "bone " << b;
  }
  // TED Gesture from the same FK: the neck above the spine, the nose in front (toward +z in its axes).
  auto g = as_tensor(smplx_to_keypoints(m, smplx_rest_skeleton(), ted_gesture()), m.n_frames, 10).to(torch::kFloat64);
  EXPECT_LT((g.select(1, 1) - g.select(1, 0)).select(1, 1).mean().item<double>(), -0.15);
  EXPECT_GT((g.select(1, 2) - g.select(1, 1)).select(1, 2).mean().item<double>(), 0.0);
}

// ---------------------------------------------------------------------------------------------- joint maps

TEST(MotionJointMap, PresetsYamlAndErrors) {
  for (const auto& n : joint_map_presets()) {
    JointMap m = load_joint_map(n);
    EXPECT_EQ(m.name, n);
    EXPECT_GE(m.entries.size(), 43u) << n;
  }
  EXPECT_THROW(load_joint_map("no_such_preset_or_file"), Error);
  const char* yaml = "name: mine\nunits_per_metre: 100\nup: +y\nforward: +z\njoints:\n  spine: Chest\n  neck: Head\n"
                     "  nose: {joint: Head, offset: [0, 5, 10]}\n";
  JointMap m = parse_joint_map(yaml, "mine.yml");
  ASSERT_EQ(m.entries.size(), 3u);
  EXPECT_TRUE(m.entries[2].has_offset);
  EXPECT_EQ(m.entries[2].offset[2], 10);
  auto expect_error = [](const std::string& y, const std::string& needle) {
    try {
      parse_joint_map(y, "m.yml");
      ADD_FAILURE() << "accepted " << y;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error("joints:\n  elbow: X\n", "unknown keypoint 'elbow'");
  expect_error("joints: &a [*a]\n", "anchors and aliases");
  expect_error("joints:\n  spine: {joint: X, offset: [1, 2]}\n", "offset must be [x, y, z]");
  expect_error("joint:\n  spine: X\n", "unknown key 'joint'");
  expect_error("up: sideways\njoints:\n  spine: X\n", "'up' must be auto");
  // Naming a joint the file lacks: an error listing the joints it has.
  BvhClip c = parse_bvh_string(kSmallBvh, "small.bvh");
  try {
    resolve_joint_map(parse_joint_map("joints:\n  spine: Chest\n  neck: Neck\n", "m.yml"), c.skeleton, "small.bvh");
    ADD_FAILURE();
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("joint 'Neck' is not in small.bvh"), std::string::npos) << w;
    EXPECT_NE(w.find("its joints: Hips, Chest, Head, Fixed"), std::string::npos) << w;
  }
  ResolvedMap r = resolve_joint_map(m, c.skeleton, "small.bvh");
  EXPECT_NEAR(r.metres_per_unit, 0.01, 1e-12);
  EXPECT_THROW(require_complete(r, ted_expressive(), "small.bvh"), Error);
}

TEST(MotionJointMap, DetectsPresetsAndAxes) {
  HA2G_REQUIRE_SHARED(kZeggs);
  BvhClip c = read_bvh(shared(kZeggs), BvhLimits{}, true);
  EXPECT_EQ(detect_joint_map(c.skeleton), "zeggs");
  ResolvedMap r = resolve_joint_map(load_joint_map("zeggs"), c.skeleton, "zeggs.bvh");
  // ZEGGS: y up, facing +z, centimetres → camera frame x = +x (the subject's left), y = −y, z = −z.
  const Mat3 want{{{1, 0, 0}, {0, -1, 0}, {0, 0, -1}}};
  EXPECT_LT(max_abs_diff(r.bvh_to_camera, want), 1e-9);
  EXPECT_NEAR(r.metres_per_unit, 0.01, 1e-12);
  JointMap autounits = load_joint_map("zeggs");
  autounits.units_per_metre = 0;
  EXPECT_NEAR(resolve_joint_map(autounits, c.skeleton, "zeggs.bvh").metres_per_unit, 0.01, 1e-12);
}

// ---------------------------------------------------------------------------------------------- round trips

// ZEGGS → keypoints → BVH on its own skeleton → FK again: the bone directions come back (cos > 0.999).
TEST(MotionRetarget, ZeggsRoundTripReproducesBoneDirections) {
  HA2G_REQUIRE_SHARED(kZeggs);
  const BvhClip clip = read_bvh(shared(kZeggs));
  EXPECT_EQ(clip.n_frames, 2065);
  EXPECT_EQ(clip.skeleton.joints.size(), 75u);
  const ResolvedMap map = resolve_joint_map(load_joint_map("zeggs"), clip.skeleton, "zeggs.bvh");
  const Skeleton& sk = ted_expressive();
  const int64_t T = clip.n_frames;
  const auto kp = bvh_to_keypoints(clip, map, sk);
  RetargetStats st;
  const auto ch = keypoints_to_bvh(kp.data(), T, sk, clip.skeleton, map, RetargetOptions{}, &st);
  std::ostringstream os;
  write_bvh(os, clip.skeleton, ch.data(), T, clip.frame_time);
  const BvhClip back = parse_bvh_string(os.str(), "roundtrip.bvh");
  ASSERT_EQ(back.n_frames, T);
  const auto kp2 = bvh_to_keypoints(back, map, sk);
  auto cos = bone_cosines(as_tensor(kp, T, 43), as_tensor(kp2, T, 43), sk);
  const double mean = cos.mean().item<double>(), mn = cos.min().item<double>();
  std::printf("ZEGGS round trip: bone cos mean %.6f min %.6f (solver: mean %.6f min %.6f, %d joints solved, %d at rest)\n",
              mean, mn, st.mean_cos, st.min_cos, st.solved_joints, st.rest_joints);
  EXPECT_GT(mean, 0.999);
  auto per_bone = std::get<0>(cos.min(0));
  auto per_bone_mean = cos.mean(0);
  for (int b = 0; b < sk.n_bones(); ++b) {
    EXPECT_GT(per_bone[b].item<double>(), 0.99) << "bone " << b;
    if (getenv("HA2G_VERBOSE")) std::printf("bone %d (%s→%s): mean %.6f min %.6f\n", b, sk.joint_names[size_t(sk.bones[size_t(b)].parent)].c_str(), sk.joint_names[size_t(sk.bones[size_t(b)].child)].c_str(), per_bone_mean[b].item<double>(), per_bone[b].item<double>());
  }
  // The keypoints themselves: metres, an upright speaker (neck above spine in y-down axes).
  auto k = as_tensor(kp, T, 43);
  EXPECT_LT((k.select(1, 1) - k.select(1, 0)).select(1, 1).mean().item<double>(), -0.1);
}

// Generated gestures onto the ZEGGS character and back: they agree with the keypoints they came from
// (mean cos > 0.99 on the arms and fingers); the file keeps ZEGGS's hierarchy; unmapped joints stay at rest
// and the root in place.
TEST(MotionRetarget, GeneratedGesturesOntoZeggsAndBack) {
  HA2G_REQUIRE_SHARED(kZeggs);
  HA2G_REQUIRE_SHARED("data/motion/beat2_2_scott_0_1_1_first4s.wav");
  const std::string d = temp_dir("motion_gen");
  std::string out;
  const std::string cmd = exe() + " generate --audio " + shared("data/motion/beat2_2_scott_0_1_1_first4s.wav") +
                          " --words " + shared("data/motion/beat2_2_scott_0_1_1_first4s.words.tsv") +
                          " --formats json,bvh --bvh-skeleton " + shared(kZeggs) + " --out " + d + " -q --seed 3";
  ASSERT_EQ(run(cmd, &out), 0) << out;
  const Motion g = load_motion(d + "/gestures.json");
  const BvhClip avatar = read_bvh(shared(kZeggs), BvhLimits{}, true);
  const BvhClip b = read_bvh(d + "/gestures.bvh");
  ASSERT_EQ(b.n_frames, g.n_frames());
  EXPECT_NEAR(b.frame_time, 1.0 / 15, 1e-6);
  ASSERT_EQ(b.skeleton.joints.size(), avatar.skeleton.joints.size());
  for (size_t i = 0; i < b.skeleton.joints.size(); ++i) {
    EXPECT_EQ(b.skeleton.joints[i].name, avatar.skeleton.joints[i].name);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(b.skeleton.joints[i].offset[size_t(k)], avatar.skeleton.joints[i].offset[size_t(k)], 1e-5);
  }
  const ResolvedMap map = resolve_joint_map(load_joint_map("zeggs"), b.skeleton, "gestures.bvh");
  const auto kp = bvh_to_keypoints(b, map, ted_expressive());
  auto cos = bone_cosines(g.keypoints, as_tensor(kp, b.n_frames, 43), ted_expressive());
  std::vector<int64_t> arms_fingers;
  for (int64_t i = 3; i <= 36; ++i) arms_fingers.push_back(i);  // L upper/fore arm, 15 L finger bones, R likewise
  auto af = cos.index_select(1, torch::tensor(arms_fingers));
  std::printf("generated → ZEGGS → keypoints: arms+fingers cos mean %.5f min %.5f; all bones mean %.5f\n",
              af.mean().item<double>(), af.min().item<double>(), cos.mean().item<double>());
  EXPECT_GT(af.mean().item<double>(), 0.99);
  // Arms are exact swings: every frame, both sides.
  for (int bone : {3, 4, 20, 21}) EXPECT_GT(cos.select(1, bone).min().item<double>(), 0.999) << "bone " << bone;
  const int hips = b.skeleton.find("Hips"), knee = b.skeleton.find("LeftLeg"), toe = b.skeleton.find("RightToeBase");
  for (int64_t t = 0; t < b.n_frames; ++t) {
    const float* f = b.frame(t);
    EXPECT_NEAR(f[1], 87.035881, 1e-3);  // root position: its rest offset
    for (int j : {knee, toe})
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(f[b.skeleton.joints[size_t(j)].first_channel + c], 0, 1e-4);
    for (int c = 3; c < 6; ++c) EXPECT_NEAR(f[b.skeleton.joints[size_t(hips)].first_channel + c], 0, 1e-3);
  }
}

// ---------------------------------------------------------------------------------------------- the CLI

TEST(MotionCli, ConvertBetweenFormats) {
  HA2G_REQUIRE_SHARED(kZeggs);
  HA2G_REQUIRE_SHARED(kBeat2);
  const std::string d = temp_dir("motion_cli");
  std::string out;
  // SMPL-X → keypoints at 15 fps (the CLI): 4 s → 60 frames.
  ASSERT_EQ(run(exe() + " motion convert " + shared(kBeat2) + " --out " + d + "/scott.json", &out), 0) << out;
  EXPECT_NE(out.find("60 frames at 15 fps"), std::string::npos) << out;
  Motion s = load_motion(d + "/scott.json");
  EXPECT_EQ(s.n_frames(), 60);
  EXPECT_EQ(s.skeleton->name, "ted_expressive");
  // The rest through the library call the CLI makes (each ha2g start costs seconds on a loaded machine).
  auto convert = [&](const std::string& in, const std::string& o, MotionConvertOptions opt = {}) {
    return convert_motion(in, d + "/" + o, opt).summary;
  };
  MotionConvertOptions g;
  g.skeleton = "ted_gesture";
  g.fps = 30;
  convert(shared(kBeat2), "scott_g.npy", g);
  EXPECT_EQ(load_npy(d + "/scott_g.npy").sizes().vec(), (std::vector<int64_t>{120, 10, 3}));
  // … onto ZEGGS, and the ZEGGS BVH to keypoints and back onto its own skeleton.
  MotionConvertOptions z;
  z.bvh_skeleton = shared(kZeggs);
  EXPECT_NE(convert(d + "/scott.json", "scott_zeggs.bvh", z).find("zeggs joint map"), std::string::npos);
  MotionConvertOptions f30;
  f30.fps = 30;
  convert(shared(kZeggs), "zeggs.npy", f30);
  EXPECT_EQ(load_npy(d + "/zeggs.npy").size(0), 2065);
  convert(shared(kZeggs), "zeggs_back.bvh", f30);
  EXPECT_EQ(read_bvh(d + "/zeggs_back.bvh").n_frames, 2065);
  // ZEGGS at 15 fps: 2065 frames of 30 fps = 68.83 s → 1033 frames.
  convert(shared(kZeggs), "zeggs15.json");
  EXPECT_EQ(load_motion(d + "/zeggs15.json").n_frames(), 1033);
  // Our own BVH export reads back with the ha2g preset (detected).
  convert(d + "/scott.json", "scott_ha2g.bvh");
  convert(d + "/scott_ha2g.bvh", "scott_again.json");
  Motion again = load_motion(d + "/scott_again.json");
  auto cos = bone_cosines(s.keypoints, again.keypoints, ted_expressive());
  EXPECT_GT(cos.min().item<double>(), 0.999);
  // info and maps
  EXPECT_EQ(motion_file_info(shared(kZeggs), {})["detected_map"], "zeggs");
  EXPECT_EQ(motion_file_info(shared(kBeat2), {})["frames"], 120);
  ASSERT_EQ(run(exe() + " motion maps --show genea", &out), 0) << out;
  EXPECT_NE(out.find("b_l_wrist"), std::string::npos) << out;
}

// A BEAT v1-style header (frames and frame time of 120 fps over lines at a lower rate): the lines count,
// --fps gives their rate, with a warning.
TEST(MotionCli, InconsistentBvhHeaderTakesFps) {
  const std::string d = temp_dir("motion_header");
  std::string text = kSmallBvh;
  text.replace(text.find("Frames: 2"), 9, "Frames: 16");
  text.replace(text.find("Frame Time: 0.0333333"), 21, "Frame Time: 0.008333");
  write(d + "/lying.bvh", text);
  write(d + "/map.yml", "up: +y\nforward: +z\njoints:\n  spine: Hips\n  neck: Chest\n  left_shoulder: Fixed\n  right_shoulder: Head\n");
  std::string out;
  // The map does not cover TED-Expressive: a clear error listing what is missing.
  EXPECT_NE(run(exe() + " motion convert " + d + "/lying.bvh --bvh-map " + d + "/map.yml --out " + d + "/x.json", &out), 0);
  EXPECT_NE(out.find("maps no joint of"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(d + "/x.json"));
  motion::SourceOptions so;
  so.bvh_map = d + "/map.yml";
  so.fallback_fps = 15;
  so.warn = false;
  // Through the library with a complete (if silly) map: every keypoint on one of the four joints.
  std::string full = "up: +y\nforward: +z\nunits_per_metre: 100\njoints:\n";
  for (const auto& n : ted_expressive().joint_names)
    full += "  " + n + ": " + (n == "spine" ? "Hips" : n == "neck" ? "Chest" : n.rfind("left", 0) == 0 ? "Fixed" : "Head") + "\n";
  write(d + "/full.yml", full);
  so.bvh_map = d + "/full.yml";
  KeypointClip kc = load_motion_keypoints(d + "/lying.bvh", ted_expressive(), so);
  EXPECT_EQ(kc.keypoints.size(0), 2);
  EXPECT_EQ(kc.fps, 15);
  ASSERT_EQ(kc.warnings.size(), 1u);
  EXPECT_NE(kc.warnings[0].find("says 16 frames at 120 fps"), std::string::npos) << kc.warnings[0];
  so.source_fps = 60;
  EXPECT_EQ(load_motion_keypoints(d + "/lying.bvh", ted_expressive(), so).fps, 60);
}

// Bad files: one line "error: …", exit ≠ 0, nothing written.
TEST(MotionCli, BadInputsFailCleanly) {
  const std::string d = temp_dir("motion_bad");
  std::string ok = kSmallBvh;
  auto edit = [&](const std::string& from, const std::string& to) {
    std::string t = ok;
    t.replace(t.find(from), from.size(), to);
    return t;
  };
  std::vector<std::pair<std::string, std::string>> files = {
      {"brace.bvh", edit("  JOINT Fixed\n  {", "  JOINT Fixed\n")},
      {"channels.bvh", edit("CHANNELS 3 Xrotation Yrotation Zrotation", "CHANNELS 3 Xrotation Yrotation")},
      {"values.bvh", edit("0 91 0 0 0 0 0 0 0 0 0 90", "0 91 0 0 0 0 0 0 0 0 0 90 1 2")},
      {"nan.bvh", edit("1 90 2 10", "1 NaN 2 10")},
      {"header.bvh", "HIERARCHY\n" + std::string(size_t(6) << 20, '\n')},
      {"shapes.npz", make_npz({{"poses.npy", serialize_npy(torch::zeros({4, 100}))}})},
      {"pickle.npz", make_npz({{"poses.npy", raw_npy("|O", "(4,)", "\x80\x02N.")}})},
      {"cut.npz", make_npz({{"poses.npy", serialize_npy(torch::zeros({40, 165}))}}).substr(0, 9000)},
      {"huge.bvh", ""},
  };
  // A "1 GB" header: a sparse file, refused after the first MiBs without reading the rest.
  write(d + "/huge.bvh", "HIERARCHY\n");
  fs::resize_file(d + "/huge.bvh", uintmax_t(1) << 30);
  for (const auto& [name, bytes] : files) {
    if (!bytes.empty()) write(d + "/" + name, bytes);
    const std::string target = d + "/" + name + ".out.json";
    try {
      convert_motion(d + "/" + name, target, {});
      ADD_FAILURE() << name << " accepted";
    } catch (const Error& e) {
      const std::string w = e.what();
      EXPECT_EQ(w.find('\n'), std::string::npos) << name << ": " << w;
      EXPECT_NE(w.find(name), std::string::npos) << name << ": " << w;
    }
    EXPECT_FALSE(fs::exists(target)) << name;
  }
  // Through the executable: the one line, the exit status, nothing written.
  for (const char* name : {"pickle.npz", "huge.bvh"}) {
    std::string out;
    const std::string target = d + "/" + name + ".cli.bvh";
    EXPECT_NE(run(exe() + " motion convert " + d + "/" + name + " --out " + target, &out), 0) << name;
    EXPECT_EQ(out.rfind("error: ", 0), 0u) << name << ": " << out;
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << name << ": " << out;
    EXPECT_FALSE(fs::exists(target)) << name;
  }
  fs::remove(d + "/huge.bvh");
  // A map naming a joint the character lacks: the error lists the joints it has (before any work).
  HA2G_REQUIRE_SHARED(kZeggs);
  write(d + "/wrong.yml", "joints:\n  spine: Chest\n");
  MotionConvertOptions o;
  o.bvh_skeleton = shared(kZeggs);
  o.bvh_map = d + "/wrong.yml";
  try {
    convert_motion(d + "/nan.bvh", d + "/w.bvh", o);
    ADD_FAILURE();
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("joint 'Chest' is not in"), std::string::npos) << w;
    EXPECT_NE(w.find("its joints: Hips, Spine, Spine1"), std::string::npos) << w;
  }
  EXPECT_FALSE(fs::exists(d + "/w.bvh"));
}

// ---------------------------------------------------------------------------------------------- datasets

namespace {

// The words TSV of the shared sample as a Praat TextGrid with a "words" tier (BEAT2 ships TextGrids).
void write_textgrid(const std::string& tsv, const std::string& path, double duration) {
  std::ifstream in(tsv);
  std::vector<std::tuple<double, double, std::string>> w;
  double a, b;
  std::string word;
  while (in >> a >> b >> word) w.emplace_back(a, b, word);
  std::vector<std::tuple<double, double, std::string>> iv;
  double t = 0;
  for (const auto& [s, e, x] : w) {
    if (s > t) iv.emplace_back(t, s, "");
    iv.emplace_back(s, e, x);
    t = e;
  }
  if (t < duration) iv.emplace_back(t, duration, "");
  std::ofstream o(path);
  o << "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\nxmin = 0\nxmax = " << duration
    << "\ntiers? <exists>\nsize = 1\nitem []:\n    item [1]:\n        class = \"IntervalTier\"\n        name = \"words\"\n"
    << "        xmin = 0\n        xmax = " << duration << "\n        intervals: size = " << iv.size() << "\n";
  for (size_t i = 0; i < iv.size(); ++i)
    o << "        intervals [" << i + 1 << "]:\n            xmin = " << std::get<0>(iv[i]) << "\n            xmax = "
      << std::get<1>(iv[i]) << "\n            text = \"" << std::get<2>(iv[i]) << "\"\n";
}

// A folder laid out like BEAT2 from the shared sample: the same take under several names and splits.
std::string make_beat2_root(const std::string& d) {
  const std::string root = d + "/beat_english_v2.0.0";
  for (const char* sub : {"smplxflame_30", "wave16k", "textgrid"}) fs::create_directories(root + "/" + sub);
  const std::vector<std::pair<std::string, std::string>> takes = {
      {"2_scott_0_1_1", "train"}, {"2_scott_0_2_2", "train"}, {"2_scott_0_3_3", "train"},
      {"2_scott_0_4_4", "val"},   {"2_scott_0_5_5", "test"},  {"4_lawrence_0_1_1", "train"},
      {"2_scott_0_6_6", "additional"}};
  std::ofstream csv(root + "/train_test_split.csv");
  csv << "id,type\n";
  for (const auto& [id, type] : takes) {
    csv << id << "," << type << "\n";
    fs::copy_file(shared(kBeat2), root + "/smplxflame_30/" + id + ".npz");
    fs::copy_file(shared("data/motion/beat2_2_scott_0_1_1_first4s.wav"), root + "/wave16k/" + id + ".wav");
    write_textgrid(shared("data/motion/beat2_2_scott_0_1_1_first4s.words.tsv"), root + "/textgrid/" + id + ".TextGrid", 4.0);
  }
  csv << "2_scott_0_9_9,train\n";  // listed, but its files are missing
  return root;
}

}  // namespace

TEST(MotionDataset, BuildFromBeat2AndTrain) {
  HA2G_REQUIRE_SHARED(kBeat2);
  const std::string d = temp_dir("motion_beat2");
  const std::string root = make_beat2_root(d);
  std::string out;
  ASSERT_EQ(run(exe() + " dataset build --from beat2 " + root + " --speakers 2 --out " + d + "/ds -q", &out), 0) << out;
  EXPECT_NE(out.find("used (train 3 / val 1 / test 1)"), std::string::npos) << out;
  EXPECT_NE(out.find("missing smplxflame_30 1"), std::string::npos) << out;
  EXPECT_NE(out.find("other speaker 1"), std::string::npos) << out;
  ASSERT_EQ(run(exe() + " dataset info " + d + "/ds --json", &out), 0) << out;
  auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["skeleton"], "ted_expressive");
  EXPECT_GT(j["splits"]["train"].get<int64_t>(), 0) << out;
  EXPECT_GT(j["splits"]["val"].get<int64_t>(), 0) << out;
  EXPECT_EQ(j["speakers"].get<int64_t>(), 2);  // row 0 + 2_scott
  // The listing behind it (each ha2g start costs seconds on a loaded machine): --max-clips keeps the first
  // take of each split in CSV order, --beat2-additional adds the additional take to training.
  data::Beat2Options bo;
  bo.max_clips = 1;
  const auto one = data::beat2_clips(root, bo);
  ASSERT_EQ(one.clips.size(), 3u);
  EXPECT_EQ(one.clips[0].name, "2_scott_0_1_1");
  EXPECT_EQ(one.clips[1].split, "val");
  EXPECT_EQ(one.report["skipped"]["beyond --max-clips"], 4) << one.report.dump();
  bo = {};
  bo.additional = true;
  bo.speakers = data::parse_speaker_list("2");
  const auto add = data::beat2_clips(root, bo);
  ASSERT_EQ(add.clips.size(), 6u);
  EXPECT_EQ(add.clips.back().name, "2_scott_0_6_6");
  EXPECT_EQ(add.clips.back().split, "train");
  EXPECT_EQ(add.clips.back().speaker, "2_scott");
  EXPECT_THROW(data::parse_speaker_list("2,x"), Error);
  // One epoch of the tiny config on it.
  ASSERT_EQ(run(exe() + " train --config " + ha2g::test::source_dir() + "/configs/tiny.yml --data " + d + "/ds --out " + d +
                    "/run --epochs 1 --set batch_size=2 --set eval_batch_size=2 --limit-train 2 --limit-val 2 --threads 2 -q",
                &out),
            0)
      << out;
  EXPECT_TRUE(fs::exists(d + "/run/metrics.jsonl")) << out;
  // Not a BEAT2 folder: one line.
  try {
    data::beat2_clips(d, {});
    ADD_FAILURE() << "not a BEAT2 folder, accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not a BEAT2 folder"), std::string::npos) << e.what();
  }
}

// configs/beat2.yml is the published TED-Expressive configuration under its own name, reading the fastText
// `.vec` this build takes (docs/training.md says so).
TEST(MotionDataset, Beat2ConfigIsThePublishedTedExpressiveOne) {
  ModelConfig b = load_model_config(ha2g::test::source_dir() + "/configs/beat2.yml");
  const ModelConfig e = load_model_config(ha2g::test::source_dir() + "/configs/ted_expressive.yml");
  EXPECT_EQ(b.name, "beat2_hierarchy");
  EXPECT_EQ(fs::path(b.wordembed_path).extension(), ".vec");
  b.name = e.name;
  b.wordembed_path = e.wordembed_path;
  EXPECT_EQ(config_json(b).dump(), config_json(e).dump());
}

// clips.jsonl takes motion files as keypoints: a BVH (our conversion of the sample) and the SMPL-X npz,
// at their own frame rates.
TEST(MotionDataset, ClipsManifestAcceptsMotionFiles) {
  HA2G_REQUIRE_SHARED(kBeat2);
  HA2G_REQUIRE_SHARED(kZeggs);
  const std::string d = temp_dir("motion_clips");
  std::string out;
  ASSERT_EQ(run(exe() + " motion convert " + shared(kBeat2) + " --fps 30 --out " + d + "/take_zeggs.bvh --bvh-skeleton " + shared(kZeggs), &out), 0) << out;
  fs::copy_file(shared(kBeat2), d + "/take.npz");
  fs::copy_file(shared("data/motion/beat2_2_scott_0_1_1_first4s.wav"), d + "/take.wav");
  fs::copy_file(shared("data/motion/beat2_2_scott_0_1_1_first4s.words.tsv"), d + "/take.tsv");
  std::ofstream m(d + "/clips.jsonl");
  m << R"({"name": "a", "audio": "take.wav", "keypoints": "take.npz", "words": "take.tsv", "video": "v", "split": "train"})" "\n"
    << R"({"name": "b", "audio": "take.wav", "keypoints": "take_zeggs.bvh", "words": "take.tsv", "video": "v", "split": "train"})" "\n"
    << R"({"name": "c", "audio": "take.wav", "keypoints": "take.npz", "fps": 30, "words": "take.tsv", "video": "v", "split": "val"})" "\n";
  m.close();
  ASSERT_EQ(run(exe() + " dataset build --clips " + d + " --out " + d + "/ds -q", &out), 0) << out;
  ASSERT_EQ(run(exe() + " dataset info " + d + "/ds --json", &out), 0) << out;
  auto j = nlohmann::json::parse(out);
  EXPECT_EQ(j["splits"]["train"].get<int64_t>(), 4) << out;  // 2 windows per 4-s clip
  EXPECT_EQ(j["splits"]["val"].get<int64_t>(), 2) << out;
}
