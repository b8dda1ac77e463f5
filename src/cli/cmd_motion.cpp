// `ha2g motion convert|info|maps`: real motion in and out (BVH of any hierarchy, SMPL-X .npz, our files).
#include <cstdio>
#include <memory>

#include "app/motion_convert.h"
#include "cli/command.h"
#include "motion/joint_map.h"

namespace ha2g::cli {
namespace {

struct Args {
  std::string in, out, skeleton, bvh_map, smplx_model, smplx_world = "y_up", bvh_skeleton, avatar_map;
  double fps = 15, source_fps = 0;
  bool json = false;
};

MotionConvertOptions options(const Args& a) {
  MotionConvertOptions o;
  o.fps = a.fps;
  o.skeleton = a.skeleton;
  o.source.bvh_map = a.bvh_map;
  o.source.smplx_model = a.smplx_model;
  o.source.smplx_world = motion::parse_smplx_world(a.smplx_world);
  o.source.source_fps = a.source_fps;
  o.source.fallback_fps = a.fps;
  o.bvh_skeleton = a.bvh_skeleton;
  o.bvh_map = a.avatar_map;
  return o;
}

void add_source_options(CLI::App* c, Args& a) {
  c->add_option("--skeleton", a.skeleton, "ted_expressive (43 keypoints, default) | ted_gesture (10)");
  c->add_option("--bvh-map", a.bvh_map,
                "joint map of a BVH input: beat | zeggs | genea | ha2g or a YAML file (default: detected from the joint names)");
  c->add_option("--smplx-model", a.smplx_model,
                "SMPLX_NEUTRAL/MALE/FEMALE .npz from the SMPL-X site: rest skeleton from the clip's betas "
                "(default: the built-in rest skeleton)");
  c->add_option("--smplx-world", a.smplx_world, "y_up (BEAT2, EMAGE, AMASS; default) | camera (ExPose poses)");
  c->add_option("--source-fps", a.source_fps, "frame rate of the input, overriding the file (needed for .npy)");
}

Command cmd(
    "motion",
    {"convert IN --out OUT [--fps 15] [--skeleton ted_expressive|ted_gesture] [--bvh-map NAME|FILE] [--bvh-skeleton avatar.bvh] | info FILE | maps [--show NAME]",
     "real motion in and out: BVH (any skeleton; presets beat, zeggs, genea, ha2g, or a YAML map) and SMPL-X .npz (BEAT2) to our keypoints (.json/.npy) or BVH",
     "ha2g motion convert 2_scott_0_1_1.npz --out scott.json --fps 15"},
    "Real motion in and out (docs/motion.md):\n"
    "  convert IN --out OUT   BVH (any skeleton) / SMPL-X .npz (BEAT2) / gestures.json / .npy → .json, .npy or .bvh\n"
    "  info FILE              what a motion file holds (joints, frames, rate, header problems, joint map)\n"
    "  maps [--show NAME]     the joint-map presets (and one as a YAML template)",
    [](CLI::App& app) {
      app.require_subcommand(1);
      auto a = std::make_shared<Args>();
      CLI::App* cv = app.add_subcommand(
          "convert",
          "Convert a motion file, resampled to --fps with the dataset builder's resampler. A .bvh output goes onto\n"
          "--bvh-skeleton (any character, with --avatar-map); without it a BVH input goes back onto its own\n"
          "skeleton and other inputs onto ha2g's skeleton.\n"
          "Example: ha2g motion convert take.bvh --out take.json && ha2g motion convert take.json --out avatar.bvh "
          "--bvh-skeleton avatar.bvh");
      cv->add_option("in", a->in, "input: .bvh, .npz (SMPL-X), gestures.json or .npy")->required();
      cv->add_option("--out", a->out, "output: .json, .npy or .bvh")->required();
      cv->add_option("--fps", a->fps, "output frame rate (also used for a BVH whose header contradicts its motion lines)")
          ->capture_default_str();
      add_source_options(cv, *a);
      cv->add_option("--bvh-skeleton", a->bvh_skeleton, "character BVH to retarget a .bvh output onto (its hierarchy and rest pose)");
      cv->add_option("--avatar-map", a->avatar_map, "joint map of --bvh-skeleton (default: detected)");

      CLI::App* inf = app.add_subcommand("info", "Describe a motion file (.bvh, .npz, gestures.json, .npy)");
      inf->add_option("file", a->in, "the file")->required();
      inf->add_option("--bvh-map", a->bvh_map, "joint map to check against a BVH (default: detected)");
      inf->add_flag("--json", a->json, "machine-readable output");

      auto show = std::make_shared<std::string>();
      CLI::App* maps = app.add_subcommand("maps", "List the joint-map presets; --show NAME prints one as a YAML template");
      maps->add_option("--show", *show, "preset to print");

      return [=]() -> int {
        if (cv->parsed()) {
          MotionConvertReport r = convert_motion(a->in, a->out, options(*a));
          std::printf("%s\n", r.summary.c_str());
          return 0;
        }
        if (inf->parsed()) {
          nlohmann::json j = motion_file_info(a->in, options(*a));
          if (a->json) {
            std::printf("%s\n", j.dump(2).c_str());
            return 0;
          }
          for (auto it = j.begin(); it != j.end(); ++it) {
            std::string v = it.value().is_string() ? it.value().get<std::string>() : it.value().dump();
            if (v.size() > 300) v = v.substr(0, 297) + "...";
            std::printf("%-18s %s\n", it.key().c_str(), v.c_str());
          }
          return 0;
        }
        if (maps->parsed()) {
          if (!show->empty()) {
            std::printf("%s", motion::joint_map_preset_yaml(*show).c_str());
            return 0;
          }
          for (const auto& n : motion::joint_map_presets()) std::printf("%s\n", n.c_str());
          return 0;
        }
        return 2;
      };
    });

}  // namespace
}  // namespace ha2g::cli
