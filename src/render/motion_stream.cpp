// Streamed motion files (see motion_stream.h).
#include "render/motion_stream.h"

#include <filesystem>
#include <optional>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"
#include "io/npy.h"
#include "motion/bvh.h"
#include "motion/convert.h"
#include "render/bvh.h"

namespace ha2g {

struct MotionFileStream::Impl {
  MotionStreamFiles files;
  const Skeleton* sk = nullptr;
  double fps = 15;
  BoneLengths lengths = BoneLengths::published;
  int64_t total = -1, written = 0;
  std::unique_ptr<AtomicOutput> json, npy, bvh;
  // The JSON's frame arrays until finish(): keypoints, dir_vec_normalized, dir_vec.
  std::unique_ptr<ScratchFile> arrays[3];
  std::optional<BvhFrameWriter> bvh_frames;
  std::ostringstream text;  // one block's JSON rows
};

MotionFileStream::MotionFileStream(const MotionStreamFiles& files, const Skeleton& sk, double fps, BoneLengths lengths)
    : impl_(std::make_unique<Impl>()) {
  require(fps > 0 && std::isfinite(fps), "motion", "the frame rate must be positive");
  Impl& s = *impl_;
  s.files = files;
  s.sk = &sk;
  s.fps = fps;
  s.lengths = lengths;
  if (!files.json.empty()) {
    s.json = std::make_unique<AtomicOutput>(files.json);
    const std::string dir = std::filesystem::path(files.json).parent_path().string();
    for (auto& a : s.arrays) a = std::make_unique<ScratchFile>(dir.empty() ? "." : dir);
  }
  if (!files.npy.empty()) s.npy = std::make_unique<AtomicOutput>(files.npy);
  if (!files.bvh.empty()) {
    s.bvh = std::make_unique<AtomicOutput>(files.bvh);
    if (!files.bvh_character) s.bvh_frames.emplace(sk);
  }
}

MotionFileStream::~MotionFileStream() = default;

int64_t MotionFileStream::frames_written() const { return impl_->written; }

void MotionFileStream::append(const torch::Tensor& normalized, int64_t total_frames) {
  Impl& s = *impl_;
  require(total_frames > 0, "motion", "the motion has no frames");
  require(s.total < 0 || s.total == total_frames, "motion", "the motion's length changed while it was written");
  const Motion m = motion_from_normalized(normalized, *s.sk, s.fps, s.lengths);
  const int64_t n = m.n_frames();
  require(s.written + n <= total_frames, "motion",
          "more frames than announced (" + std::to_string(s.written + n) + " > " + std::to_string(total_frames) + ")");
  if (s.total < 0) {
    // The headers that hold the length.
    s.total = total_frames;
    if (s.npy) {
      const std::string h = npy_header({total_frames, s.sk->n_joints, 3}, torch::kFloat32);
      s.npy->stream().write(h.data(), std::streamsize(h.size()));
    }
    if (s.bvh_frames) {
      s.bvh_frames->header(s.bvh->stream(), total_frames, s.fps);
    } else if (s.bvh) {
      motion::write_bvh_header(s.bvh->stream(), s.files.bvh_character->skeleton(), total_frames, 1.0 / s.fps);
    }
  }
  if (n == 0) return;
  if (s.json) {
    const torch::Tensor* parts[3] = {&m.keypoints, &m.normalized, &m.dir_vec};
    for (int k = 0; k < 3; ++k) {
      s.text.str("");
      if (s.written > 0) s.text.put(',');
      write_json_rows(s.text, *parts[k]);
      const std::string t = s.text.str();
      s.arrays[k]->append(t.data(), t.size());
    }
  }
  if (s.npy)
    s.npy->stream().write(static_cast<const char*>(m.keypoints.data_ptr()),
                          std::streamsize(size_t(m.keypoints.numel()) * sizeof(float)));
  if (s.bvh_frames) {
    s.bvh_frames->frames(s.bvh->stream(), unit_directions(m));
  } else if (s.bvh) {
    const std::vector<float> v = s.files.bvh_character->channels(m.keypoints, *s.sk);
    motion::write_bvh_frames(s.bvh->stream(), s.files.bvh_character->skeleton(), v.data(), n);
  }
  s.written += n;
}

std::vector<std::string> MotionFileStream::finish(const nlohmann::json& info) {
  Impl& s = *impl_;
  require(s.total > 0 && s.written == s.total, "motion",
          "the motion ended after " + std::to_string(s.written) + " of " + std::to_string(std::max<int64_t>(s.total, 0)) +
              " frames");
  std::vector<std::string> paths;
  if (s.json) {
    std::ostream& os = s.json->stream();
    os << motion_json_head(*s.sk, s.fps, s.total, info);
    const char* keys[3] = {"keypoints", "dir_vec_normalized", "dir_vec"};
    for (int k = 0; k < 3; ++k) {
      os << ",\n \"" << keys[k] << "\": [";
      s.arrays[k]->copy_to(os);
      os << ']';
      s.arrays[k].reset();
    }
    os << "\n}\n";
    s.json->commit();
    paths.push_back(s.files.json);
  }
  if (s.npy) {
    s.npy->commit();
    paths.push_back(s.files.npy);
  }
  if (s.bvh) {
    s.bvh->commit();
    paths.push_back(s.files.bvh);
  }
  return paths;
}

}  // namespace ha2g
