// Motion files → keypoints, keypoints → BVH characters (see convert.h).
#include "motion/convert.h"

#include <cctype>
#include <cmath>
#include <cstdio>

#include "common/error.h"

namespace ha2g::motion {
namespace {

torch::Tensor to_tensor(std::vector<float>&& v, int64_t T, int64_t J) {
  auto t = torch::from_blob(v.data(), {T, J, 3}, torch::kFloat32).clone();
  v.clear();
  return t;
}

ResolvedMap resolve_for(const BvhSkeleton& sk, const std::string& spec, const std::string& source) {
  std::string name = spec;
  if (name.empty()) {
    name = detect_joint_map(sk);
    require(!name.empty(), source,
            "no joint-map preset fits this skeleton; give --bvh-map with a YAML map (its joints: " + sk.joint_list() + ")");
  }
  return resolve_joint_map(load_joint_map(name), sk, source);
}

template <typename... A>
std::string fmt(const char* f, A... a) {
  char buf[1024];
  std::snprintf(buf, sizeof buf, f, a...);
  return buf;
}

}  // namespace


KeypointClip load_motion_keypoints(const std::string& path, const Skeleton& sk, const SourceOptions& opt) {
  require(opt.source_fps >= 0 && opt.source_fps <= 1000 && std::isfinite(opt.source_fps), "--source-fps", "must be in (0, 1000]");
  KeypointClip out;
  const std::string ext = lower_ext(path);
  if (ext == "bvh") {
    BvhClip clip = read_bvh(path);
    ResolvedMap map = resolve_for(clip.skeleton, opt.bvh_map, path);
    require_complete(map, sk, path);
    // Frame times are written with 6–8 digits (0.008333, 0.06666667): a rate that close to a whole number
    // is that whole number, so resampling to it is the identity.
    double header_fps = 1.0 / clip.frame_time;
    if (std::fabs(header_fps - std::round(header_fps)) < 1e-4 * header_fps) header_fps = std::round(header_fps);
    out.fps = opt.source_fps > 0 ? opt.source_fps : header_fps;
    if (!clip.header_consistent()) {
      // Real headers lie (BEAT v1: 7669 frames at 120 fps declared over 957 lines at 15 fps): trust the lines.
      const double declared_s = double(clip.declared_frames) * clip.frame_time;
      if (opt.source_fps <= 0) out.fps = opt.fallback_fps;
      out.warnings.push_back(fmt("%s: the header says %lld frames at %.4g fps (%.1f s) but the file has %lld motion "
                                 "lines; taking them at %.4g fps (%s)",
                                 path.c_str(), (long long)clip.declared_frames, header_fps, declared_s,
                                 (long long)clip.n_frames, out.fps,
                                 opt.source_fps > 0 ? "--source-fps" : "--fps; --source-fps overrides"));
    }
    std::vector<float> kp = bvh_to_keypoints(clip, map, sk);
    out.keypoints = to_tensor(std::move(kp), clip.n_frames, sk.n_joints);
    out.kind = "bvh";
    out.detail = fmt("BVH, %zu joints, %lld frames at %.4g fps, joint map %s, %.4g m per unit", clip.skeleton.joints.size(),
                     (long long)clip.n_frames, out.fps, map.name.c_str(), map.metres_per_unit);
  } else if (ext == "npz") {
    SmplxMotion m = read_smplx_npz(path);
    SmplxSkeleton s = opt.smplx_model.empty() ? smplx_rest_skeleton() : smplx_skeleton_from_model(opt.smplx_model, m.betas);
    out.fps = opt.source_fps > 0 ? opt.source_fps : m.fps;
    require(out.fps > 0, path, "no 'mocap_frame_rate' in the file: give --source-fps");
    std::vector<float> kp = smplx_to_keypoints(m, s, sk, opt.smplx_world);
    out.keypoints = to_tensor(std::move(kp), m.n_frames, sk.n_joints);
    out.kind = "smplx";
    out.detail = fmt("SMPL-X, %lld frames at %.4g fps, %s", (long long)m.n_frames, out.fps, s.origin.c_str());
  } else {
    fail(path, "not a motion file this reader knows (.bvh, .npz)");
  }
  if (opt.warn)
    for (const auto& w : out.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  return out;
}

BvhRetargeter::BvhRetargeter(const std::string& character_bvh, const std::string& map_spec) : path_(character_bvh) {
  clip_ = read_bvh(character_bvh, BvhLimits{}, /*header_only=*/true);
  map_ = resolve_for(clip_.skeleton, map_spec, character_bvh);
}

std::vector<float> BvhRetargeter::channels(const torch::Tensor& keypoints, const Skeleton& sk, RetargetStats* stats) const {
  require(keypoints.dim() == 3 && keypoints.size(1) == sk.n_joints && keypoints.size(2) == 3 && keypoints.size(0) > 0,
          "retarget", "keypoints must be (T, " + std::to_string(sk.n_joints) + ", 3)");
  torch::Tensor k = keypoints.to(torch::kFloat32).contiguous();
  require(torch::isfinite(k).all().item<bool>(), "retarget", "the keypoints contain NaN or Inf");
  return keypoints_to_bvh(k.data_ptr<float>(), k.size(0), sk, clip_.skeleton, map_, RetargetOptions{}, stats);
}

RetargetStats BvhRetargeter::write(const std::string& path, const torch::Tensor& keypoints, const Skeleton& sk,
                                   double fps) const {
  require(fps > 0 && std::isfinite(fps), "retarget", "the frame rate must be positive");
  RetargetStats st;
  const std::vector<float> v = channels(keypoints, sk, &st);
  write_bvh_file(path, clip_.skeleton, v.data(), st.frames, 1.0 / fps);
  return st;
}

std::string BvhRetargeter::describe() const {
  return map_.name + " joint map onto " + path_ + " (" + std::to_string(clip_.skeleton.joints.size()) + " joints)";
}

}  // namespace ha2g::motion
