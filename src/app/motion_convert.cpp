// Motion conversion between our files, BVH and SMPL-X (see motion_convert.h).
#include "app/motion_convert.h"

#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "common/error.h"
#include "io/npz.h"
#include "render/bvh.h"
#include "skeleton/skeleton.h"

namespace ha2g {
namespace {

std::string ext_of(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  for (char& c : e) c = char(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

const Skeleton& requested_skeleton(const MotionConvertOptions& opt) {
  return skeleton_by_name(opt.skeleton.empty() ? "ted_expressive" : opt.skeleton);
}

}  // namespace

Motion load_any_motion(const std::string& path, const MotionConvertOptions& opt, std::string* detail,
                       std::vector<std::string>* warnings) {
  if (motion::is_motion_file(path)) {
    const Skeleton& sk = requested_skeleton(opt);
    motion::KeypointClip kc = motion::load_motion_keypoints(path, sk, opt.source);
    Motion m;
    m.skeleton = &sk;
    m.fps = kc.fps;
    m.keypoints = kc.keypoints;
    if (detail) *detail = kc.detail;
    if (warnings) *warnings = kc.warnings;
    return m;
  }
  const std::string e = ext_of(path);
  require(e == ".json" || e == ".npy", path, "unknown motion format (expected .bvh, .npz, .json or .npy)");
  Motion m = load_motion(path);
  if (e == ".npy" && opt.source.source_fps > 0) m.fps = opt.source.source_fps;
  if (!opt.skeleton.empty())
    require(skeleton_by_name(opt.skeleton).name == m.skeleton->name, path,
            "holds a " + m.skeleton->name + " motion, not " + opt.skeleton);
  if (detail)
    *detail = std::string(e == ".json" ? "gestures.json (ha2g)" : ".npy") + ", " + m.skeleton->name + ", " +
              std::to_string(m.n_frames()) + " frames at " + std::to_string(m.fps).substr(0, 5) + " fps";
  return m;
}

MotionConvertReport convert_motion(const std::string& in, const std::string& out, const MotionConvertOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  require(opt.fps > 0 && opt.fps <= 1000, "--fps", "must be in (0, 1000]");
  const std::string oe = ext_of(out);
  require(oe == ".json" || oe == ".npy" || oe == ".bvh", out, "unknown output format (expected .json, .npy or .bvh)");
  // The character and its map are checked before any work.
  std::unique_ptr<motion::BvhRetargeter> onto;
  if (oe == ".bvh" && !opt.bvh_skeleton.empty()) {
    // --bvh-map names the map of the one BVH involved; with a BVH input too, --avatar-map (bvh_map) is the character's.
    const std::string map = !opt.bvh_map.empty() ? opt.bvh_map : ext_of(in) != ".bvh" ? opt.source.bvh_map : "";
    onto = std::make_unique<motion::BvhRetargeter>(opt.bvh_skeleton, map);
  } else if (oe == ".bvh" && ext_of(in) == ".bvh") {
    onto = std::make_unique<motion::BvhRetargeter>(in, opt.bvh_map.empty() ? opt.source.bvh_map : opt.bvh_map);
  } else {
    require(opt.bvh_skeleton.empty(), "--bvh-skeleton", "only applies to a .bvh output");
  }
  MotionConvertReport rep;
  Motion src = load_any_motion(in, opt, &rep.source_detail, &rep.warnings);
  const Skeleton& sk = *src.skeleton;
  rep.source_frames = src.n_frames();
  rep.source_fps = src.fps;
  Motion m;
  m.skeleton = &sk;
  m.fps = opt.fps;
  if (std::abs(src.fps - opt.fps) < 1e-6 * opt.fps) {
    m.keypoints = src.keypoints;
    m.dir_vec = src.dir_vec;
    m.normalized = src.normalized;
  } else {
    const double duration = double(src.n_frames()) / src.fps;
    m.keypoints = resample_pose_seq(src.keypoints, duration, opt.fps).contiguous();
  }
  require(m.n_frames() > 0, in, "no frames left after resampling to " + std::to_string(opt.fps) + " fps");
  m.info["source"] = {{"file", in}, {"detail", rep.source_detail}, {"fps", src.fps}, {"frames", src.n_frames()}};
  rep.frames = m.n_frames();
  rep.fps = m.fps;
  if (oe == ".json") {
    write_motion_json(out, m);
    rep.output_detail = "keypoints " + sk.name;
  } else if (oe == ".npy") {
    write_motion_npy(out, m);
    rep.output_detail = "keypoints " + sk.name + " (T, " + std::to_string(sk.n_joints) + ", 3)";
  } else if (onto) {
    const motion::RetargetStats st = onto->write(out, m.keypoints, sk, m.fps);
    char buf[160];
    std::snprintf(buf, sizeof buf, "; bone directions: mean cos %.4f, min %.4f", st.mean_cos, st.min_cos);
    rep.output_detail = "BVH, " + onto->describe() + buf;
  } else {
    write_bvh(out, m);
    rep.output_detail = "BVH, ha2g " + sk.name + " skeleton";
  }
  rep.output = out;
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  char buf[512];
  std::snprintf(buf, sizeof buf, "wrote %s: %lld frames at %.4g fps (%s) from %s [%s] in %.2f s", out.c_str(),
                (long long)rep.frames, rep.fps, rep.output_detail.c_str(), in.c_str(), rep.source_detail.c_str(),
                rep.seconds);
  rep.summary = buf;
  return rep;
}

nlohmann::json motion_file_info(const std::string& path, const MotionConvertOptions& opt) {
  nlohmann::json j{{"file", path}};
  const std::string e = ext_of(path);
  if (e == ".bvh") {
    motion::BvhClip c = motion::read_bvh(path);
    const std::string map = motion::detect_joint_map(c.skeleton);
    nlohmann::json joints = nlohmann::json::array();
    for (const auto& jt : c.skeleton.joints) joints.push_back(jt.name);
    j.update({{"format", "bvh"},
              {"joints", joints},
              {"channels", c.skeleton.n_channels},
              {"declared_frames", c.declared_frames},
              {"motion_lines", c.n_frames},
              {"frame_time", c.frame_time},
              {"header_fps", 1.0 / c.frame_time},
              {"header_consistent", c.header_consistent()},
              {"detected_map", map}});
    const std::string use = opt.source.bvh_map.empty() ? map : opt.source.bvh_map;
    if (!use.empty()) {
      motion::ResolvedMap r = motion::resolve_joint_map(motion::load_joint_map(use), c.skeleton, path);
      j["map"] = {{"name", r.name}, {"metres_per_unit", r.metres_per_unit}};
    }
    return j;
  }
  if (e == ".npz") {
    NpzReader z = NpzReader::open(path);
    j["format"] = "npz";
    j["arrays"] = z.names();
    if (z.has("poses")) {
      motion::SmplxMotion m = motion::read_smplx_npz(path);
      j.update({{"smplx", true},
                {"frames", m.n_frames},
                {"fps", m.fps},
                {"seconds", m.fps > 0 ? double(m.n_frames) / m.fps : 0.0},
                {"betas", m.betas.size()},
                {"gender", m.gender},
                {"model", m.model}});
    }
    return j;
  }
  Motion m = load_any_motion(path, opt);
  j.update({{"format", e.substr(1)}, {"skeleton", m.skeleton->name}, {"frames", m.n_frames()}, {"fps", m.fps}});
  return j;
}

}  // namespace ha2g
