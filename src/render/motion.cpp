// Motion construction and the gestures.json / gestures.npy formats (see motion.h).
#include "render/motion.h"

#include <charconv>
#include <cmath>
#include <ostream>

#include "common/atomic_file.h"
#include "common/error.h"
#include "io/npy.h"
#include "motion/convert.h"

namespace ha2g {

// Writes a float32 tensor's rows (its dimension 0) as nested JSON arrays separated by commas, shortest
// round-trip decimal per value. Streamed so a one-hour motion (≈20 M numbers) never becomes a JSON DOM.
void write_json_rows(std::ostream& os, const torch::Tensor& t) {
  torch::Tensor c = t.to(torch::kFloat32).contiguous();
  const float* p = c.data_ptr<float>();
  const auto sizes = c.sizes().vec();
  const int nd = int(sizes.size());
  if (nd == 0) fail("json", "cannot write a scalar as an array");
  char buf[32];
  int64_t idx = 0;
  // Recursive lambda over dimensions; the innermost one prints numbers.
  std::function<void(int)> rec = [&](int d) {
    for (int64_t i = 0; i < sizes[size_t(d)]; ++i) {
      if (i) os.put(',');
      if (d + 1 == nd) {
        float v = p[idx++];
        if (!std::isfinite(v)) {
          os << "null";  // JSON has no NaN/Inf
        } else {
          auto r = std::to_chars(buf, buf + sizeof buf, v);
          os.write(buf, r.ptr - buf);
        }
      } else {
        os.put('[');
        rec(d + 1);
        os.put(']');
      }
    }
  };
  rec(0);
}

void write_json_array(std::ostream& os, const torch::Tensor& t) {
  os.put('[');
  write_json_rows(os, t);
  os.put(']');
}

std::string motion_json_head(const Skeleton& sk, double fps, int64_t n_frames, const nlohmann::json& info) {
  nlohmann::json head;
  head["format"] = "ha2g-gestures";
  head["version"] = 1;
  head["fps"] = fps;
  head["n_frames"] = n_frames;
  head["skeleton"] = sk.name;
  head["joint_names"] = sk.joint_names;
  nlohmann::json bones = nlohmann::json::array();
  for (const auto& b : sk.bones) bones.push_back({b.parent, b.child, b.length});
  head["bones"] = bones;
  head["mean_dir_vec"] = sk.mean_dir_vec;
  if (info.is_object())
    for (auto it = info.begin(); it != info.end(); ++it) head[it.key()] = it.value();
  // Metadata first (small, readable at the top of the file), then the frame arrays.
  std::string h = head.dump(1);
  h.pop_back();  // the closing '}'
  while (!h.empty() && (h.back() == '\n' || h.back() == ' ')) h.pop_back();
  return h;
}

namespace {

// Nested JSON number arrays → float32 tensor of the expected shape (Error naming `path`/`key` otherwise).
torch::Tensor json_to_tensor(const nlohmann::json& j, const std::vector<int64_t>& shape, const std::string& path,
                             const std::string& key) {
  int64_t n = 1;
  for (auto s : shape) n *= s;
  torch::Tensor out = torch::empty(shape, torch::kFloat32);
  float* p = out.data_ptr<float>();
  int64_t idx = 0;
  std::function<void(const nlohmann::json&, size_t)> rec = [&](const nlohmann::json& v, size_t d) {
    if (d == shape.size()) {
      if (v.is_number()) {
        p[idx++] = v.get<float>();
      } else if (v.is_null()) {
        p[idx++] = std::nanf("");
      } else {
        fail(path, "\"" + key + "\" holds a non-number");
      }
      return;
    }
    require(v.is_array() && int64_t(v.size()) == shape[d], path,
            "\"" + key + "\" must have shape " + shape_str(shape));
    for (const auto& e : v) rec(e, d + 1);
  };
  rec(j, 0);
  require(idx == n, path, "\"" + key + "\" has the wrong number of values");
  return out;
}

}  // namespace

BoneLengths parse_bone_lengths(const std::string& s) {
  if (s == "published") return BoneLengths::published;
  if (s == "rigid") return BoneLengths::rigid;
  fail("--bone-lengths", "expected published or rigid, got '" + s + "'");
}

const char* bone_lengths_name(BoneLengths b) { return b == BoneLengths::rigid ? "rigid" : "published"; }

Motion motion_from_normalized(const torch::Tensor& normalized, const Skeleton& sk, double fps, BoneLengths lengths) {
  require(normalized.dim() == 2 && normalized.size(1) == sk.pose_dim(), "motion",
          "normalized vectors must be (T, " + std::to_string(sk.pose_dim()) + "), got " +
              shape_str(normalized.sizes().vec()));
  Motion m;
  m.skeleton = &sk;
  m.fps = fps;
  m.normalized = normalized.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  m.dir_vec = denormalize_dir_vec(m.normalized, sk).contiguous();
  torch::Tensor v = m.dir_vec;
  if (lengths == BoneLengths::rigid)
    v = torch::nn::functional::normalize(v.reshape({-1, sk.n_bones(), 3}),
                                         torch::nn::functional::NormalizeFuncOptions().dim(-1).eps(1e-12));
  m.keypoints = dir_vec_to_keypoints(v, sk).contiguous();
  return m;
}

torch::Tensor unit_directions(const Motion& m) {
  namespace F = torch::nn::functional;
  const Skeleton& sk = *m.skeleton;
  torch::Tensor v = m.dir_vec.defined() ? m.dir_vec.reshape({-1, sk.n_bones(), 3})
                                        : keypoints_to_dir_vec(m.keypoints, sk).reshape({-1, sk.n_bones(), 3});
  return F::normalize(v, F::NormalizeFuncOptions().dim(-1).eps(1e-12));
}

void write_motion_json(const std::string& path, const Motion& m) {
  require(m.skeleton && m.keypoints.defined(), path, "no motion to write");
  write_file_atomic(path, [&](std::ostream& os) {
    os << motion_json_head(*m.skeleton, m.fps, m.n_frames(), m.info) << ",\n \"keypoints\": ";
    write_json_array(os, m.keypoints);
    if (m.normalized.defined()) {
      os << ",\n \"dir_vec_normalized\": ";
      write_json_array(os, m.normalized);
    }
    if (m.dir_vec.defined()) {
      os << ",\n \"dir_vec\": ";
      write_json_array(os, m.dir_vec);
    }
    os << "\n}\n";
  });
}

void write_motion_npy(const std::string& path, const Motion& m) {
  require(m.keypoints.defined(), path, "no motion to write");
  save_npy(path, m.keypoints.to(torch::kFloat32).contiguous());
}

Motion load_motion(const std::string& path, BoneLengths lengths) {
  if (motion::is_motion_file(path)) {  // BVH / SMPL-X: keypoints with the detected joint map
    motion::KeypointClip kc = motion::load_motion_keypoints(path, ted_expressive());
    Motion m;
    m.skeleton = &ted_expressive();
    m.fps = kc.fps;
    m.keypoints = kc.keypoints;
    return m;
  }
  const bool is_npy = path.size() >= 4 && path.compare(path.size() - 4, 4, ".npy") == 0;
  if (is_npy) {
    torch::Tensor t = load_npy(path).to(torch::kFloat32);
    require(t.dim() == 2 || t.dim() == 3, path, "expected (T, J, 3), (T, 3J), (T, B, 3) or (T, 3B), got " +
                                                     shape_str(t.sizes().vec()));
    require(t.size(0) > 0, path, "the motion has no frames");
    const int64_t last = t.dim() == 3 ? t.size(1) * t.size(2) : t.size(1);
    require(t.dim() == 2 || t.size(2) == 3, path, "the last dimension must be 3, got " + shape_str(t.sizes().vec()));
    require(torch::isfinite(t).all().item<bool>(), path, "the motion contains NaN or Inf");
    for (const Skeleton* sk : {&ted_expressive(), &ted_gesture()}) {
      if (last == 3 * sk->n_joints) {
        Motion m;
        m.skeleton = sk;
        m.keypoints = t.reshape({t.size(0), sk->n_joints, 3}).contiguous();
        return m;
      }
      if (last == sk->pose_dim()) return motion_from_normalized(t.reshape({t.size(0), -1}), *sk, 15.0, lengths);
    }
    fail(path, "unknown skeleton for shape " + shape_str(t.sizes().vec()) +
                   " (expected 43 or 10 joints, or 126 or 27 normalized values per frame)");
  }
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_file(path, size_t(4) << 30));
  } catch (const nlohmann::json::exception& e) {
    fail(path, std::string("not valid JSON: ") + e.what());
  }
  require(j.is_object(), path, "expected a JSON object");
  require(j.value("format", "") == "ha2g-gestures", path, "not a ha2g gestures file (\"format\" is not \"ha2g-gestures\")");
  require(j.contains("skeleton") && j["skeleton"].is_string(), path, "missing \"skeleton\"");
  const Skeleton& sk = skeleton_by_name(j["skeleton"].get<std::string>());
  require(j.contains("n_frames") && j["n_frames"].is_number_integer(), path, "missing \"n_frames\"");
  const int64_t T = j["n_frames"].get<int64_t>();
  require(T > 0 && T < (int64_t(1) << 31), path, "bad \"n_frames\"");
  double fps = j.value("fps", 15.0);
  require(fps > 0 && fps <= 1000, path, "bad \"fps\"");
  Motion m;
  if (j.contains("dir_vec_normalized")) {
    m = motion_from_normalized(json_to_tensor(j["dir_vec_normalized"], {T, sk.pose_dim()}, path, "dir_vec_normalized"),
                               sk, fps, lengths);
  } else {
    require(j.contains("keypoints"), path, "missing \"keypoints\"");
    m.skeleton = &sk;
    m.fps = fps;
    m.keypoints = json_to_tensor(j["keypoints"], {T, sk.n_joints, 3}, path, "keypoints");
  }
  require(torch::isfinite(m.keypoints).all().item<bool>(), path, "the motion contains NaN or Inf");
  for (const char* k : {"model", "settings", "audio"})
    if (j.contains(k)) m.info[k] = j[k];
  return m;
}

}  // namespace ha2g
