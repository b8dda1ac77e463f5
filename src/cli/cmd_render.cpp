// `ha2g render`: any motion file (gestures.json / .npy) → MP4 with the speech, beside a second motion, or
// beside the source video with its audio (--video).
#include <cstdio>
#include <filesystem>
#include <memory>

#include "audio/audio.h"
#include "cli/audio_args.h"
#include "cli/command.h"
#include "common/error.h"
#include "motion/convert.h"
#include "render/draw.h"
#include "render/motion.h"
#include "render/side_by_side.h"
#include "render/video.h"

namespace ha2g::cli {
namespace {

Command render_cmd(
    "render",
    {"--motion FILE [--audio FILE | --video FILE [--start S] [--audio-stream N]] --out x.mp4 [--side-by-side other.json] [--png-frame N]",
     "renders any motion file: the skeleton with the speech, beside a second motion, or beside the source video with its audio",
     "ha2g render --video talk.mp4 --motion talk/gestures.json --out talk_side_by_side.mp4"},
    "Render a motion (gestures.json, or .npy of keypoints T×J×3 / normalized vectors T×126) to an MP4\n"
    "with the speech muxed in; --side-by-side adds a second motion in a panel to the right; --video shows the\n"
    "source video on the left with its own audio (the published demo's layout; --start and --audio-stream\n"
    "default to what gestures.json recorded); --png-frame N writes one frame as PNG instead.",
    [](CLI::App& app) {
      auto motion = std::make_shared<std::string>();
      auto in = std::make_shared<AudioArgs>();
      auto out = std::make_shared<std::string>();
      auto other = std::make_shared<std::string>();
      auto codec = std::make_shared<std::string>("auto");
      auto width = std::make_shared<int>(640), height = std::make_shared<int>(480);
      auto png = std::make_shared<int64_t>(-1);
      auto quiet = std::make_shared<bool>(false);
      auto bvh_skeleton = std::make_shared<std::string>(), bvh_map = std::make_shared<std::string>();
      app.add_option("--motion", *motion, "gestures.json or .npy")->required();
      add_audio_args(app, *in, "speech to mux in (optional; any audio or video file)", true, false);
      app.add_option("--out", *out, "output .mp4 (or .png with --png-frame)")->required();
      app.add_option("--side-by-side", *other, "a second motion shown to the right");
      app.add_option("--codec", *codec, "auto | h264 | mpeg4")->default_val("auto");
      app.add_option("--width", *width, "panel width")->default_val(640);
      app.add_option("--height", *height, "panel height")->default_val(480);
      app.add_option("--png-frame", *png, "write frame N as a PNG instead of a video");
      app.add_option("--bvh-skeleton", *bvh_skeleton,
                     "also write the motion retargeted onto this character's BVH, as OUT with the extension .bvh");
      app.add_option("--bvh-map", *bvh_map, "joint map of --bvh-skeleton: beat | zeggs | genea | ha2g | a YAML file");
      app.add_flag("-q,--quiet", *quiet, "no progress bar");
      return [=]() {
        std::unique_ptr<motion::BvhRetargeter> onto;
        if (!bvh_skeleton->empty()) onto = std::make_unique<motion::BvhRetargeter>(*bvh_skeleton, *bvh_map);
        Motion a = load_motion(*motion);
        DrawOptions d;
        d.width = *width;
        d.height = *height;
        if (*png >= 0) {
          require(*png < a.n_frames(), "--png-frame",
                  "frame " + std::to_string(*png) + " is past the end (" + std::to_string(a.n_frames()) + " frames)");
          write_frame_png(*out, a, *png, d);
          std::printf("wrote %s\n", out->c_str());
          return 0;
        }
        if (!in->video.empty()) {
          require(other->empty(), "--side-by-side", "give either a second motion or --video, not both");
          // The speech of a generated motion began at its recorded start, in its recorded stream.
          SideBySideSource src{in->video, in->stream, in->start};
          const nlohmann::json au =
              a.info.is_object() && a.info.contains("audio") ? a.info["audio"] : nlohmann::json::object();
          if (in->start_opt->count() == 0 && au.is_object() && au.value("start", 0.0) > 0) src.start_s = au.value("start", 0.0);
          if (in->stream_opt->count() == 0 && au.is_object() && au.contains("stream") && au.value("n_audio_streams", 1) > 1)
            src.audio_stream = au.value("stream", -1);
          SideBySideOptions so;
          so.height = *height;
          so.skeleton_width = *width;
          so.video.codec = *codec;
          so.limits = audio_input(*in, "soxr_hq").read.limits;
          so.progress = !*quiet;
          SideBySideReport r = render_side_by_side(*out, a, src, so);
          std::printf("wrote %s (%lld frames at %.2f fps, %dx%d, %s)\n", out->c_str(), (long long)r.frames, r.fps, r.width,
                      r.height, r.audio ? "with the source's audio" : "no audio");
          return 0;
        }
        std::vector<Motion> ms{a};
        if (!other->empty()) ms.push_back(load_motion(*other));
        std::vector<const Motion*> ptrs;
        for (auto& m : ms) ptrs.push_back(&m);
        std::vector<float> samples;
        if (!in->audio.empty()) samples = media::load_audio_input(audio_input(*in, "soxr_hq"));  // playback: fast path
        VideoOptions v;
        v.codec = *codec;
        render_video(*out, ptrs, other->empty() ? std::vector<std::string>{} : std::vector<std::string>{"A", "B"},
                     samples.empty() ? 0 : 16000, samples.empty() ? AudioSource() : audio_from_buffer(samples.data(), int64_t(samples.size())),
                     d, v, !*quiet);
        std::printf("wrote %s (%lld frames)\n", out->c_str(), (long long)a.n_frames());
        if (onto) {
          const std::string bvh = std::filesystem::path(*out).replace_extension(".bvh").string();
          onto->write(bvh, a.keypoints, *a.skeleton, a.fps);
          std::printf("wrote %s (%s)\n", bvh.c_str(), onto->describe().c_str());
        }
        return 0;
      };
    });

}  // namespace
}  // namespace ha2g::cli
