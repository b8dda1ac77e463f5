// Tests of src/render: gestures.json/.npy round trips, the BVH export (read back by a small BVH parser
// here, FK compared with the keypoints), the cairo renderer and the FFmpeg MP4 writer.
#include <cairo.h>
extern "C" {
#include <libavformat/avformat.h>
}

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"
#include "io/npy.h"
#include "render/bvh.h"
#include "render/draw.h"
#include "render/motion.h"
#include "render/motion_stream.h"
#include "motion/convert.h"
#include "render/video.h"
#include "testing.h"

namespace fs = std::filesystem;
using namespace ha2g;

namespace {

// A plausible motion: the mean pose plus smooth per-bone oscillations (normalized space).
torch::Tensor wavy_normalized(int64_t T, const Skeleton& sk, double amp = 0.25) {
  auto t = torch::arange(T, torch::kFloat64).unsqueeze(1);
  auto c = torch::arange(sk.pose_dim(), torch::kFloat64).unsqueeze(0);
  return (amp * torch::sin(t * 0.21 + c * 0.7) * torch::cos(c * 1.3)).to(torch::kFloat32);
}

// ---- a minimal BVH reader: hierarchy, channels, frames; forward kinematics ----
struct BvhJoint {
  std::string name;
  int parent = -1;
  double off[3] = {0, 0, 0};
  std::vector<std::string> channels;
  bool end_site = false;
};
struct Bvh {
  std::vector<BvhJoint> joints;  // incl. end sites (no channels), in file order
  int64_t frames = 0;
  double frame_time = 0;
  std::vector<std::vector<double>> values;
};

Bvh parse_bvh(const std::string& text) {
  std::istringstream in(text);
  std::string tok;
  Bvh b;
  in >> tok;
  if (tok != "HIERARCHY") throw std::runtime_error("no HIERARCHY");
  std::vector<int> stack;
  int current = -1;
  while (in >> tok) {
    if (tok == "ROOT" || tok == "JOINT") {
      BvhJoint j;
      in >> j.name;
      j.parent = stack.empty() ? -1 : stack.back();
      b.joints.push_back(j);
      current = int(b.joints.size()) - 1;
    } else if (tok == "End") {
      in >> tok;  // Site
      BvhJoint j;
      j.name = "end";
      j.end_site = true;
      j.parent = stack.back();
      b.joints.push_back(j);
      current = int(b.joints.size()) - 1;
    } else if (tok == "{") {
      stack.push_back(current);
    } else if (tok == "}") {
      stack.pop_back();
    } else if (tok == "OFFSET") {
      auto& j = b.joints[size_t(stack.back())];
      in >> j.off[0] >> j.off[1] >> j.off[2];
    } else if (tok == "CHANNELS") {
      int n;
      in >> n;
      auto& j = b.joints[size_t(stack.back())];
      for (int i = 0; i < n; ++i) {
        in >> tok;
        j.channels.push_back(tok);
      }
    } else if (tok == "MOTION") {
      break;
    } else {
      throw std::runtime_error("unexpected token " + tok);
    }
  }
  if (!stack.empty()) throw std::runtime_error("unbalanced braces");
  in >> tok >> b.frames;  // Frames:
  if (tok != "Frames:") throw std::runtime_error("no Frames:");
  in >> tok >> tok >> b.frame_time;  // Frame Time:
  size_t nch = 0;
  for (auto& j : b.joints) nch += j.channels.size();
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::istringstream ls(line);
    std::vector<double> v;
    double x;
    while (ls >> x) v.push_back(x);
    if (v.size() != nch) throw std::runtime_error("frame with " + std::to_string(v.size()) + " values");
    b.values.push_back(v);
  }
  return b;
}

using M3 = std::array<std::array<double, 3>, 3>;
M3 mm(const M3& a, const M3& b) {
  M3 c{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) c[i][j] += a[i][k] * b[k][j];
  return c;
}
M3 axis_rot(char axis, double deg) {
  double r = deg * M_PI / 180, c = std::cos(r), s = std::sin(r);
  if (axis == 'X') return {{{1, 0, 0}, {0, c, -s}, {0, s, c}}};
  if (axis == 'Y') return {{{c, 0, s}, {0, 1, 0}, {-s, 0, c}}};
  return {{{c, -s, 0}, {s, c, 0}, {0, 0, 1}}};
}

// World positions of every joint (by name, end sites skipped) for one frame.
std::map<std::string, std::array<double, 3>> bvh_fk(const Bvh& b, int64_t frame) {
  std::vector<M3> rot(b.joints.size());
  std::vector<std::array<double, 3>> pos(b.joints.size());
  size_t k = 0;
  std::map<std::string, std::array<double, 3>> out;
  const auto& v = b.values[size_t(frame)];
  for (size_t i = 0; i < b.joints.size(); ++i) {
    const auto& j = b.joints[i];
    M3 local{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
    double tr[3] = {0, 0, 0};
    for (const auto& ch : j.channels) {
      double x = v[k++];
      if (ch.find("position") != std::string::npos) tr[ch[0] - 'X'] = x;
      else local = mm(local, axis_rot(ch[0], x));
    }
    M3 pr = j.parent < 0 ? M3{{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}} : rot[size_t(j.parent)];
    std::array<double, 3> pp = j.parent < 0 ? std::array<double, 3>{0, 0, 0} : pos[size_t(j.parent)];
    std::array<double, 3> off{j.off[0] + tr[0], j.off[1] + tr[1], j.off[2] + tr[2]};
    for (int a = 0; a < 3; ++a) pos[i][size_t(a)] = pp[size_t(a)] + pr[a][0] * off[0] + pr[a][1] * off[1] + pr[a][2] * off[2];
    rot[i] = mm(pr, local);
    if (!j.end_site) out[j.name] = pos[i];
  }
  return out;
}

}  // namespace

TEST(RenderMotion, FromNormalizedMatchesSkeletonConversion) {
  const Skeleton& sk = ted_expressive();
  auto n = wavy_normalized(20, sk);
  Motion m = motion_from_normalized(n, sk);
  EXPECT_EQ(m.n_frames(), 20);
  EXPECT_TRUE(torch::allclose(m.dir_vec, n + sk.mean_dir_vec_tensor()));
  EXPECT_TRUE(torch::allclose(m.keypoints, dir_vec_to_keypoints(m.dir_vec, sk)));
  Motion r = motion_from_normalized(n, sk, 15, BoneLengths::rigid);
  // Rigid: every bone has its table length.
  for (int b = 0; b < sk.n_bones(); ++b) {
    auto d = r.keypoints.select(1, sk.bones[size_t(b)].child) - r.keypoints.select(1, sk.bones[size_t(b)].parent);
    EXPECT_NEAR((d.norm(2, -1) - sk.bones[size_t(b)].length).abs().max().item<double>(), 0.0, 1e-5) << b;
  }
  EXPECT_THROW(motion_from_normalized(torch::zeros({3, 125}), sk), Error);
  EXPECT_THROW(parse_bone_lengths("stretchy"), Error);
}

TEST(RenderMotion, JsonAndNpyRoundTrip) {
  const Skeleton& sk = ted_expressive();
  std::string dir = test::temp_dir("render_json");
  Motion m = motion_from_normalized(wavy_normalized(17, sk), sk);
  m.info["settings"] = {{"seed", 7}};
  write_motion_json(dir + "/g.json", m);
  write_motion_npy(dir + "/g.npy", m);
  auto j = nlohmann::json::parse(read_file(dir + "/g.json"));
  EXPECT_EQ(j["format"], "ha2g-gestures");
  EXPECT_EQ(j["n_frames"], 17);
  EXPECT_EQ(j["joint_names"].size(), 43u);
  EXPECT_EQ(j["keypoints"].size(), 17u);
  EXPECT_EQ(j["keypoints"][0].size(), 43u);
  EXPECT_EQ(j["dir_vec"][0].size(), 126u);
  EXPECT_EQ(j["settings"]["seed"], 7);
  Motion back = load_motion(dir + "/g.json");
  EXPECT_TRUE(torch::equal(back.normalized, m.normalized));  // shortest round-trip decimals are exact
  EXPECT_LT((back.keypoints - m.keypoints).abs().max().item<double>(), 1e-6);
  Motion npy = load_motion(dir + "/g.npy");
  EXPECT_TRUE(torch::equal(npy.keypoints, m.keypoints));
  EXPECT_EQ(npy.skeleton, &sk);
  // A normalized-vector npy (T, 126) is understood too.
  save_npy(dir + "/n.npy", m.normalized);
  EXPECT_TRUE(torch::allclose(load_motion(dir + "/n.npy").keypoints, m.keypoints));
  // Bad inputs: clear errors.
  save_npy(dir + "/bad.npy", torch::zeros({4, 50}));
  EXPECT_THROW(load_motion(dir + "/bad.npy"), Error);
  std::ofstream(dir + "/bad.json") << "{\"format\": \"ha2g-gestures\", \"skeleton\": \"ted_expressive\", "
                                      "\"n_frames\": 2, \"keypoints\": [[1,2]]}";
  EXPECT_THROW(load_motion(dir + "/bad.json"), Error);
  std::ofstream(dir + "/trunc.json") << "{\"format\": ";
  EXPECT_THROW(load_motion(dir + "/trunc.json"), Error);
  EXPECT_THROW(load_motion(dir + "/missing.json"), Error);
}

// gestures.json / .npy / .bvh written a block at a time are byte for byte the whole motion's files, for
// any split into blocks, with ha2g's BVH skeleton and retargeted onto a character; an unfinished or short
// stream leaves nothing behind.
TEST(RenderMotion, StreamedFilesEqualTheWholeMotionsFiles) {
  const Skeleton& sk = ted_expressive();
  const std::string dir = test::temp_dir("render_stream");
  const int64_t T = 97;
  const torch::Tensor n = wavy_normalized(T, sk);
  for (BoneLengths lengths : {BoneLengths::published, BoneLengths::rigid}) {
    Motion m = motion_from_normalized(n, sk, 15, lengths);
    m.info["settings"] = {{"seed", 7}, {"name", "x"}};
    m.info["audio"] = {{"seconds", 6.4}};
    write_motion_json(dir + "/whole.json", m);
    write_motion_npy(dir + "/whole.npy", m);
    write_bvh(dir + "/whole.bvh", m);
    write_bvh(dir + "/character.bvh", motion_from_normalized(n.narrow(0, 0, 2), sk));
    const motion::BvhRetargeter character(dir + "/character.bvh", "");
    character.write(dir + "/whole_retargeted.bvh", m.keypoints, sk, 15);
    for (const std::vector<int64_t>& split : {std::vector<int64_t>{T}, {30, 30, 30, 7}, {1, 50, 46}}) {
      for (bool retarget : {false, true}) {
        MotionStreamFiles f;
        f.json = dir + "/s.json";
        f.npy = dir + "/s.npy";
        f.bvh = dir + "/s.bvh";
        if (retarget) f.bvh_character = &character;
        MotionFileStream st(f, sk, 15, lengths);
        int64_t at = 0;
        for (int64_t k : split) {
          st.append(n.narrow(0, at, k), T);
          at += k;
        }
        EXPECT_EQ(st.frames_written(), T);
        const auto paths = st.finish(m.info);
        ASSERT_EQ(paths.size(), 3u);
        SCOPED_TRACE("split of " + std::to_string(split.size()) + (retarget ? ", retargeted" : ""));
        EXPECT_EQ(read_file(dir + "/s.json"), read_file(dir + "/whole.json"));
        EXPECT_EQ(read_file(dir + "/s.npy"), read_file(dir + "/whole.npy"));
        EXPECT_EQ(read_file(dir + "/s.bvh"), read_file(dir + (retarget ? "/whole_retargeted.bvh" : "/whole.bvh")));
      }
    }
  }
  // Unfinished (an error mid-way), or finished short: no output and no temporary left.
  const std::string d2 = test::temp_dir("render_stream_fail");
  {
    MotionStreamFiles f;
    f.json = d2 + "/g.json";
    f.npy = d2 + "/g.npy";
    MotionFileStream st(f, sk, 15, BoneLengths::published);
    st.append(n.narrow(0, 0, 10), T);
    EXPECT_THROW(st.append(n.narrow(0, 0, 10), T + 1), Error);  // the length changed
    EXPECT_THROW(st.finish({}), Error);                          // 10 of 97 frames
  }
  {
    MotionStreamFiles f;
    f.bvh = d2 + "/g.bvh";
    MotionFileStream st(f, sk, 15, BoneLengths::published);
    EXPECT_THROW(st.append(n, T - 1), Error);  // more frames than announced
  }
  EXPECT_TRUE(std::filesystem::is_empty(d2));
  MotionStreamFiles bad;
  bad.json = d2 + "/missing/g.json";
  EXPECT_THROW(MotionFileStream(bad, sk, 15, BoneLengths::published), Error);
}

TEST(RenderBvh, ParsesBackWithFrameCountAndFkReproducesKeypoints) {
  for (const Skeleton* sk : {&ted_expressive(), &ted_gesture()}) {
    Motion m = motion_from_normalized(wavy_normalized(25, *sk, 0.4), *sk, 15, BoneLengths::rigid);
    BvhOptions opt;
    Bvh b = parse_bvh(bvh_string(m, opt));
    ASSERT_EQ(b.frames, 25);
    ASSERT_EQ(int64_t(b.values.size()), 25);
    EXPECT_NEAR(b.frame_time, 1.0 / 15, 1e-8);
    double worst = 0;
    for (int64_t t = 0; t < 25; ++t) {
      auto pos = bvh_fk(b, t);
      for (int j = 0; j < sk->n_joints; ++j) {
        auto it = pos.find(sk->joint_names[size_t(j)]);
        ASSERT_NE(it, pos.end()) << sk->joint_names[size_t(j)];
        // BVH axes: (x, −y, −z) · scale.
        double e[3] = {m.keypoints[t][j][0].item<double>(), -m.keypoints[t][j][1].item<double>(),
                       -m.keypoints[t][j][2].item<double>()};
        for (int a = 0; a < 3; ++a) worst = std::max(worst, std::fabs(it->second[size_t(a)] / opt.scale - e[a]));
      }
    }
    EXPECT_LT(worst, 1e-5) << sk->name;
  }
}

TEST(RenderBvh, HandlesOppositeAndDegenerateDirections) {
  const Skeleton& sk = ted_expressive();
  // Frame 0: every bone opposite its rest direction; frame 1: the rest pose; frame 2: straight up.
  auto mean = sk.mean_dir_vec_tensor();
  auto rest = torch::nn::functional::normalize(mean.reshape({-1, 3}), torch::nn::functional::NormalizeFuncOptions().dim(1));
  auto up = torch::tensor({0.f, -1.f, 0.f}).expand({sk.n_bones(), 3});
  auto raw = torch::stack({-rest, rest, up}).reshape({3, -1});
  Motion m = motion_from_normalized(raw - mean, sk, 15, BoneLengths::rigid);
  Bvh b = parse_bvh(bvh_string(m));
  ASSERT_EQ(b.frames, 3);
  for (int64_t t = 0; t < 3; ++t) {
    auto pos = bvh_fk(b, t);
    for (int j = 0; j < sk.n_joints; ++j) {
      auto p = pos[sk.joint_names[size_t(j)]];
      EXPECT_NEAR(p[0] / 100, m.keypoints[t][j][0].item<double>(), 1e-5);
      EXPECT_NEAR(-p[1] / 100, m.keypoints[t][j][1].item<double>(), 1e-5);
      for (double v : b.values[size_t(t)]) EXPECT_TRUE(std::isfinite(v));
    }
  }
}

TEST(RenderDraw, DrawsColouredSkeletonAndWritesPng) {
  const Skeleton& sk = ted_expressive();
  Motion m = motion_from_normalized(wavy_normalized(5, sk), sk);
  DrawOptions opt;
  std::vector<uint32_t> px(size_t(opt.width * opt.height));
  Framing f = fit_framing({&m}, opt);
  EXPECT_GT(f.scale, 100);
  draw_frame(reinterpret_cast<uint8_t*>(px.data()), 4 * opt.width, 0, m, 2, f, opt, "test");
  int blue = 0, orange = 0;
  for (uint32_t p : px) {
    int r = (p >> 16) & 255, g = (p >> 8) & 255, bl = p & 255;
    if (bl > 200 && r < 120) ++blue;     // left side
    if (r > 200 && bl < 100 && g > 90) ++orange;  // right side
  }
  EXPECT_GT(blue, 200);
  EXPECT_GT(orange, 200);
  std::string dir = test::temp_dir("render_png");
  write_frame_png(dir + "/f.png", m, 0);
  cairo_surface_t* s = cairo_image_surface_create_from_png((dir + "/f.png").c_str());
  EXPECT_EQ(cairo_surface_status(s), CAIRO_STATUS_SUCCESS);
  EXPECT_EQ(cairo_image_surface_get_width(s), 640);
  cairo_surface_destroy(s);
  EXPECT_THROW(draw_frame(reinterpret_cast<uint8_t*>(px.data()), 4 * opt.width, 0, m, 5, f, opt), Error);
}

namespace {
struct Probe {
  int64_t video_frames = 0, audio_packets = 0;
  int width = 0, height = 0;
  std::string vcodec, acodec;
  double duration = 0;
};
Probe probe(const std::string& path) {
  Probe p;
  AVFormatContext* fmt = nullptr;
  if (avformat_open_input(&fmt, path.c_str(), nullptr, nullptr) < 0) throw std::runtime_error("cannot open " + path);
  avformat_find_stream_info(fmt, nullptr);
  p.duration = double(fmt->duration) / AV_TIME_BASE;
  for (unsigned i = 0; i < fmt->nb_streams; ++i) {
    auto* par = fmt->streams[i]->codecpar;
    if (par->codec_type == AVMEDIA_TYPE_VIDEO) {
      p.width = par->width;
      p.height = par->height;
      p.vcodec = avcodec_get_name(par->codec_id);
    } else if (par->codec_type == AVMEDIA_TYPE_AUDIO) {
      p.acodec = avcodec_get_name(par->codec_id);
    }
  }
  AVPacket* pkt = av_packet_alloc();
  while (av_read_frame(fmt, pkt) >= 0) {
    auto type = fmt->streams[pkt->stream_index]->codecpar->codec_type;
    if (type == AVMEDIA_TYPE_VIDEO) ++p.video_frames;
    if (type == AVMEDIA_TYPE_AUDIO) ++p.audio_packets;
    av_packet_unref(pkt);
  }
  av_packet_free(&pkt);
  avformat_close_input(&fmt);
  return p;
}
}  // namespace

TEST(RenderVideo, Mp4WithAudioHasAllFramesAndBothStreams) {
  const Skeleton& sk = ted_expressive();
  Motion m = motion_from_normalized(wavy_normalized(30, sk), sk);
  std::vector<float> audio(32000);
  for (size_t i = 0; i < audio.size(); ++i) audio[i] = 0.3f * std::sin(float(i) * 0.05f);
  std::string dir = test::temp_dir("render_mp4");
  DrawOptions d;
  d.width = 320;
  d.height = 240;
  render_video(dir + "/a.mp4", {&m}, {"ours"}, 16000, audio_from_buffer(audio.data(), int64_t(audio.size())), d, {},
               false);
  Probe p = probe(dir + "/a.mp4");
  EXPECT_EQ(p.video_frames, 30);
  EXPECT_EQ(p.width, 320);
  EXPECT_EQ(p.height, 240);
  EXPECT_TRUE(p.vcodec == "h264" || p.vcodec == "mpeg4") << p.vcodec;
  EXPECT_EQ(p.acodec, "aac");
  EXPECT_GT(p.audio_packets, 10);
  EXPECT_NEAR(p.duration, 2.0, 0.2);
  // Side by side, forced MPEG-4 part 2, no audio; the shorter motion holds its last frame.
  Motion m2 = motion_from_normalized(wavy_normalized(12, sk, 0.1), sk);
  VideoOptions v;
  v.codec = "mpeg4";
  render_video(dir + "/b.mp4", {&m, &m2}, {"a", "b"}, 0, nullptr, d, v, false);
  Probe q = probe(dir + "/b.mp4");
  EXPECT_EQ(q.video_frames, 30);
  EXPECT_EQ(q.width, 640);
  EXPECT_EQ(q.vcodec, "mpeg4");
  EXPECT_EQ(q.acodec, "");
  // No temp files left behind.
  int n = 0;
  for (auto& e : fs::directory_iterator(dir)) n += e.path().string().find(".tmp") != std::string::npos;
  EXPECT_EQ(n, 0);
}

TEST(RenderVideo, UnwritableTargetIsAClearErrorAndLeavesNothing) {
  const Skeleton& sk = ted_expressive();
  Motion m = motion_from_normalized(wavy_normalized(3, sk), sk);
  std::string dir = test::temp_dir("render_bad");
  EXPECT_THROW(render_video(dir + "/no/such/dir/x.mp4", {&m}, {}, 0, nullptr, {}, {}, false), Error);
  EXPECT_THROW(write_motion_json(dir + "/no/such/g.json", m), Error);
  EXPECT_THROW(write_bvh(dir + "/no/such/g.bvh", m), Error);
  EXPECT_THROW(render_video(dir + "/x.mp4", {&m}, {}, 0, nullptr, {}, VideoOptions{"vp9"}, false), Error);
  EXPECT_TRUE(fs::is_empty(dir));
  // An abandoned writer removes its temp file.
  {
    VideoWriter w(dir + "/y.mp4", 64, 64, 15, 0, nullptr);
    std::vector<uint32_t> px(64 * 64, 0xff204060u);
    w.add_frame(reinterpret_cast<uint8_t*>(px.data()), 256);
  }
  EXPECT_TRUE(fs::is_empty(dir));
}
