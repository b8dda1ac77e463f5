// BVH reader, forward kinematics and writer (see bvh.h).
#include "motion/bvh.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>

#include "common/atomic_file.h"
#include "common/error.h"

namespace ha2g::motion {
namespace {

// Lines of a stream in bounded blocks: a line longer than the limit is an error, never an allocation.
class LineReader {
 public:
  LineReader(std::istream& in, const std::string& source, size_t max_line)
      : in_(in), source_(source), max_line_(max_line), buf_(size_t(1) << 20) {}

  // Next line without its end-of-line; false at the end of the input.
  bool next(std::string_view& line) {
    for (;;) {
      const char* nl = static_cast<const char*>(std::memchr(buf_.data() + pos_, '\n', end_ - pos_));
      if (nl) {
        const size_t len = size_t(nl - (buf_.data() + pos_));
        line = std::string_view(buf_.data() + pos_, len);
        pos_ += len + 1;
        bytes_ += len + 1;
        ++lineno_;
        strip_cr(line);
        return true;
      }
      if (eof_) {
        if (pos_ == end_) return false;
        line = std::string_view(buf_.data() + pos_, end_ - pos_);
        bytes_ += end_ - pos_;
        pos_ = end_;
        ++lineno_;
        strip_cr(line);
        return true;
      }
      // Move the partial line to the front and read more.
      const size_t partial = end_ - pos_;
      if (partial > max_line_)
        fail(source_, "line " + std::to_string(lineno_ + 1) + ": longer than " + std::to_string(max_line_) + " bytes");
      if (partial >= buf_.size() / 2) buf_.resize(std::min(buf_.size() * 2, max_line_ + 2));
      std::memmove(buf_.data(), buf_.data() + pos_, partial);
      pos_ = 0;
      end_ = partial;
      in_.read(buf_.data() + end_, std::streamsize(buf_.size() - end_));
      const std::streamsize got = in_.gcount();
      if (got <= 0) eof_ = true;
      end_ += size_t(std::max<std::streamsize>(got, 0));
      if (in_.bad()) fail(source_, "read error");
    }
  }
  int64_t lineno() const { return lineno_; }
  uint64_t bytes() const { return bytes_; }

 private:
  static void strip_cr(std::string_view& l) {
    if (!l.empty() && l.back() == '\r') l.remove_suffix(1);
  }
  std::istream& in_;
  const std::string& source_;
  size_t max_line_;
  std::vector<char> buf_;
  size_t pos_ = 0, end_ = 0;
  bool eof_ = false;
  int64_t lineno_ = 0;
  uint64_t bytes_ = 0;
};

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\v' || c == '\f' || c == '\r'; }

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> out;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_space(line[i])) ++i;
    size_t j = i;
    while (j < line.size() && !is_space(line[j])) ++j;
    if (j > i) out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

bool parse_double(std::string_view s, double& v) {
  if (!s.empty() && s[0] == '+') s.remove_prefix(1);
  if (s.empty()) return false;
  auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool iequals(std::string_view a, const char* b) {
  const size_t n = std::strlen(b);
  if (a.size() != n) return false;
  for (size_t i = 0; i < n; ++i)
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i]))) return false;
  return true;
}

bool parse_channel(std::string_view s, Channel& c) {
  static const char* names[] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};
  for (int i = 0; i < 6; ++i)
    if (iequals(s, names[i])) {
      c = Channel(i);
      return true;
    }
  return false;
}

std::string quoted(std::string_view s) {
  std::string out = "'";
  for (char ch : s.substr(0, 40)) out.push_back(std::isprint(static_cast<unsigned char>(ch)) ? ch : '?');
  if (s.size() > 40) out += "...";
  return out + "'";
}

// The hierarchy section as a token stream that keeps line numbers and can hand out the rest of a line
// (joint names may contain spaces).
class HeaderParser {
 public:
  HeaderParser(LineReader& lr, const std::string& source, const BvhLimits& lim)
      : lr_(lr), src_(source), lim_(lim) {}

  [[noreturn]] void error(const std::string& what) const {
    fail(src_, "line " + std::to_string(lr_.lineno()) + ": " + what);
  }

  // Next token; "" at the end of the input.
  std::string_view token() {
    while (tok_ >= toks_.size()) {
      if (!lr_.next(line_)) return {};
      if (lr_.bytes() > lim_.max_header_bytes)
        error("the BVH header is larger than " + std::to_string(lim_.max_header_bytes >> 20) + " MiB");
      toks_ = split(line_);
      tok_ = 0;
    }
    return toks_[tok_++];
  }
  // The remaining tokens of the current line joined by single spaces (and consumed).
  std::string rest_of_line() {
    std::string s;
    while (tok_ < toks_.size()) {
      if (!s.empty()) s.push_back(' ');
      s.append(toks_[tok_++]);
    }
    return s;
  }
  void expect(const char* what) {
    std::string_view t = token();
    if (t.empty()) error(std::string("the file ends where '") + what + "' was expected");
    if (!iequals(t, what)) error(std::string("expected '") + what + "', found " + quoted(t));
  }
  double number(const char* what) {
    std::string_view t = token();
    double v = 0;
    if (t.empty()) error(std::string("the file ends inside ") + what);
    if (!parse_double(t, v)) error(std::string(what) + ": " + quoted(t) + " is not a number");
    if (!std::isfinite(v)) error(std::string(what) + " is not finite");
    if (std::fabs(v) > lim_.max_abs_value) error(std::string(what) + " " + quoted(t) + " is out of range");
    return v;
  }
  Vec3 offset() {
    expect("OFFSET");
    Vec3 v;
    for (double& x : v) x = number("OFFSET");
    return v;
  }

  // JOINT/ROOT body after its name: { OFFSET … CHANNELS … children… }.
  void joint_body(BvhSkeleton& sk, int id, int depth) {
    if (depth > lim_.max_depth) error("the hierarchy is nested deeper than " + std::to_string(lim_.max_depth));
    if (!pending_brace_) expect("{");
    pending_brace_ = false;
    sk.joints[size_t(id)].offset = offset();
    std::string_view t = token();
    if (iequals(t, "CHANNELS")) {
      const double n = number("CHANNELS count");
      if (n != std::floor(n) || n < 0 || n > 6) error("CHANNELS count must be 0..6");
      BvhJoint& j = sk.joints[size_t(id)];
      j.first_channel = sk.n_channels;
      bool seen[6] = {false, false, false, false, false, false};
      for (int k = 0; k < int(n); ++k) {
        std::string_view c = token();
        Channel ch;
        if (c.empty() || !parse_channel(c, ch))
          error("joint '" + j.name + "' declares " + std::to_string(int(n)) + " channels but lists " +
                std::to_string(k) + (c.empty() ? "" : " (then " + quoted(c) + ")"));
        if (seen[int(ch)]) error("joint '" + j.name + "' lists channel " + channel_name(ch) + " twice");
        seen[int(ch)] = true;
        j.channels.push_back(ch);
      }
      sk.n_channels += int(n);
      t = token();
    }
    for (;;) {
      if (t.empty()) error("the file ends inside joint '" + sk.joints[size_t(id)].name + "' (missing '}')");
      if (t == "}") return;
      if (iequals(t, "JOINT")) {
        child_joint(sk, id, depth + 1);
      } else if (iequals(t, "End")) {
        expect("Site");
        if (sk.joints[size_t(id)].has_end_site) error("joint '" + sk.joints[size_t(id)].name + "' has two End Sites");
        expect("{");
        sk.joints[size_t(id)].has_end_site = true;
        sk.joints[size_t(id)].end_site = offset();
        expect("}");
      } else if (iequals(t, "CHANNELS")) {
        error("CHANNELS of joint '" + sk.joints[size_t(id)].name + "' after its children or given twice");
      } else if (iequals(t, "MOTION")) {
        error("MOTION inside joint '" + sk.joints[size_t(id)].name + "' (missing '}')");
      } else {
        error("unexpected " + quoted(t) + " in joint '" + sk.joints[size_t(id)].name + "'");
      }
      t = token();
    }
  }

  void child_joint(BvhSkeleton& sk, int parent, int depth) {
    std::string name = rest_of_line();
    if (name.size() >= 1 && name.back() == '{') {  // "JOINT Spine {" on one line
      name.pop_back();
      while (!name.empty() && name.back() == ' ') name.pop_back();
      pending_brace_ = true;
    }
    if (name.empty()) error("a joint without a name");
    if (name.size() > lim_.max_name) error("a joint name longer than " + std::to_string(lim_.max_name) + " characters");
    if (int(sk.joints.size()) >= lim_.max_joints) error("more than " + std::to_string(lim_.max_joints) + " joints");
    if (index_.count(name)) error("two joints are called '" + name + "'");
    const int id = int(sk.joints.size());
    BvhJoint j;
    j.name = name;
    j.parent = parent;
    sk.joints.push_back(std::move(j));
    if (parent >= 0) sk.joints[size_t(parent)].children.push_back(id);
    index_[sk.joints.back().name] = id;
    joint_body(sk, id, depth);
  }

  BvhSkeleton hierarchy() {
    BvhSkeleton sk;
    std::string_view t = token();
    if (t.size() >= 3 && t.substr(0, 3) == "\xEF\xBB\xBF") t.remove_prefix(3);  // UTF-8 byte order mark
    if (!iequals(t, "HIERARCHY")) error("not a BVH file (it must start with HIERARCHY)");
    if (!iequals(token(), "ROOT")) error("expected ROOT after HIERARCHY");
    child_joint(sk, -1, 0);
    t = token();
    if (iequals(t, "ROOT")) error("more than one ROOT (only one skeleton per file is supported)");
    if (t == "}") error("unbalanced '}' after the root joint");
    if (!iequals(t, "MOTION")) error(t.empty() ? "the file ends before MOTION" : "expected MOTION, found " + quoted(t));
    if (sk.n_channels == 0) error("the hierarchy has no channels");
    return sk;
  }

  // "Frames: N" and "Frame Time: t" (tolerating "Frames:N" and extra spaces).
  void motion_header(int64_t& frames, double& frame_time) {
    std::string_view t = token();
    std::string_view num;
    if (iequals(t, "Frames:")) {
      num = token();
    } else if (t.size() > 7 && iequals(t.substr(0, 7), "Frames:")) {
      num = t.substr(7);
    } else {
      error("expected 'Frames:' after MOTION");
    }
    double f = 0;
    if (!parse_double(num, f) || f != std::floor(f) || f < 0 || f > 1e12) error("'Frames:' must be a whole number");
    frames = int64_t(f);
    expect("Frame");
    t = token();
    if (iequals(t, "Time:")) {
      num = token();
    } else if (t.size() > 5 && iequals(t.substr(0, 5), "Time:")) {
      num = t.substr(5);
    } else {
      error("expected 'Frame Time:'");
    }
    if (!parse_double(num, frame_time) || !std::isfinite(frame_time) || frame_time <= 0 || frame_time > 3600)
      error("'Frame Time:' must be a positive number of seconds");
    if (tok_ < toks_.size()) error("values on the 'Frame Time:' line");
  }

  std::map<std::string, int> index_;

 private:
  LineReader& lr_;
  const std::string& src_;
  const BvhLimits& lim_;
  std::string_view line_;
  std::vector<std::string_view> toks_;
  size_t tok_ = 0;
  bool pending_brace_ = false;
};

}  // namespace

const char* channel_name(Channel c) {
  static const char* names[] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};
  return names[int(c)];
}

EulerOrder BvhJoint::rotation_order() const {
  EulerOrder o;
  int n = 0;
  for (Channel c : channels)
    if (c >= Channel::Xrotation) o.axes[size_t(n++)] = int(c) - int(Channel::Xrotation);
  if (n == 3) return o;
  // Fewer than three rotation channels: complete the order with the missing axes (their angles are 0).
  bool used[3] = {false, false, false};
  for (int i = 0; i < n; ++i) used[o.axes[size_t(i)]] = true;
  for (int a = 0; a < 3 && n < 3; ++a)
    if (!used[a]) o.axes[size_t(n++)] = a;
  return o;
}

bool BvhJoint::has_position() const {
  for (Channel c : channels)
    if (c <= Channel::Zposition) return true;
  return false;
}

int BvhSkeleton::find(const std::string& name) const {
  for (size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return int(i);
  return -1;
}

void BvhSkeleton::finalize() {
  n_channels = 0;
  for (auto& j : joints) j.children.clear();
  for (size_t i = 0; i < joints.size(); ++i) {
    BvhJoint& j = joints[i];
    require((i == 0) == (j.parent < 0) && j.parent < int(i), "bvh", "every joint must come after its parent, one root first");
    if (j.parent >= 0) joints[size_t(j.parent)].children.push_back(int(i));
    j.first_channel = n_channels;
    n_channels += int(j.channels.size());
  }
}

std::string BvhSkeleton::joint_list() const {
  std::string s;
  for (const auto& j : joints) {
    if (!s.empty()) s += ", ";
    s += j.name;
  }
  return s;
}

BvhClip parse_bvh(std::istream& in, const std::string& source, const BvhLimits& lim, bool header_only) {
  LineReader lr(in, source, lim.max_line_bytes);
  HeaderParser hp(lr, source, lim);
  BvhClip clip;
  clip.skeleton = hp.hierarchy();
  hp.motion_header(clip.declared_frames, clip.frame_time);
  if (header_only) return clip;
  const int C = clip.skeleton.n_channels;
  std::string_view line;
  std::vector<float>& v = clip.values;
  if (clip.declared_frames > 0 && clip.declared_frames <= lim.max_frames)
    v.reserve(size_t(std::min<uint64_t>(uint64_t(clip.declared_frames) * uint64_t(C), std::min<uint64_t>(lim.max_values, uint64_t(1) << 26))));
  while (lr.next(line)) {
    size_t i = 0, count = 0;
    const size_t n = line.size();
    while (i < n && is_space(line[i])) ++i;
    if (i == n) continue;  // blank line
    if (clip.n_frames >= lim.max_frames)
      fail(source, "more than " + std::to_string(lim.max_frames) + " motion lines");
    if (uint64_t(clip.n_frames + 1) * uint64_t(C) > lim.max_values)
      fail(source, "more than " + std::to_string(lim.max_values) + " motion values");
    while (i < n) {
      size_t j = i;
      while (j < n && !is_space(line[j])) ++j;
      double x;
      if (!parse_double(line.substr(i, j - i), x))
        fail(source, "line " + std::to_string(lr.lineno()) + ": " + quoted(line.substr(i, j - i)) + " is not a number");
      if (!std::isfinite(x) || std::fabs(x) > lim.max_abs_value)
        fail(source, "line " + std::to_string(lr.lineno()) + ": value " + std::to_string(count + 1) +
                         (std::isfinite(x) ? " is out of range" : " is not finite"));
      if (++count > size_t(C))
        fail(source, "line " + std::to_string(lr.lineno()) + ": more motion values than the " + std::to_string(C) +
                         " channels of the hierarchy");
      v.push_back(float(x));
      while (j < n && is_space(line[j])) ++j;
      i = j;
    }
    if (count != size_t(C))
      fail(source, "line " + std::to_string(lr.lineno()) + ": " + std::to_string(count) + " motion values, the hierarchy has " +
                       std::to_string(C) + " channels");
    ++clip.n_frames;
  }
  if (clip.n_frames == 0) fail(source, "no motion lines after the header");
  v.shrink_to_fit();
  return clip;
}

BvhClip parse_bvh_string(const std::string& text, const std::string& source, const BvhLimits& limits) {
  std::istringstream in(text);
  return parse_bvh(in, source, limits);
}

BvhClip read_bvh(const std::string& path, const BvhLimits& limits, bool header_only) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) fail(path, "no such file");
  const uint64_t size = std::filesystem::file_size(path, ec);
  if (ec) fail(path, "cannot read");
  if (size > limits.max_file_bytes) fail(path, "larger than " + std::to_string(limits.max_file_bytes >> 20) + " MiB");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open");
  return parse_bvh(in, path, limits, header_only);
}

namespace {

// Local rotation and translation of joint `j` from its channel values.
void local_transform(const BvhJoint& j, const float* values, Mat3& rot, Vec3& trans) {
  trans = j.offset;
  Vec3 angles{0, 0, 0};
  int n = 0;
  for (size_t k = 0; k < j.channels.size(); ++k) {
    const double v = values ? double(values[j.first_channel + int(k)]) : 0.0;
    const Channel c = j.channels[k];
    if (c <= Channel::Zposition) {
      if (values) trans[size_t(int(c))] = v;
    } else {
      angles[size_t(n++)] = v;
    }
  }
  rot = euler_to_matrix(j.rotation_order(), angles);
}

}  // namespace

Pose forward_kinematics(const BvhSkeleton& sk, const float* values) {
  Pose p;
  p.rotation.resize(sk.joints.size());
  p.position.resize(sk.joints.size());
  for (size_t i = 0; i < sk.joints.size(); ++i) {
    const BvhJoint& j = sk.joints[i];
    Mat3 r;
    Vec3 t;
    local_transform(j, values, r, t);
    if (j.parent < 0) {
      p.rotation[i] = r;
      p.position[i] = t;
    } else {
      const size_t q = size_t(j.parent);
      p.rotation[i] = mul(p.rotation[q], r);
      p.position[i] = p.position[q] + rotate(p.rotation[q], t);
    }
  }
  return p;
}

Pose forward_kinematics(const BvhSkeleton& sk, const std::vector<Mat3>& local, const Vec3& root_position) {
  Pose p;
  p.rotation.resize(sk.joints.size());
  p.position.resize(sk.joints.size());
  for (size_t i = 0; i < sk.joints.size(); ++i) {
    const BvhJoint& j = sk.joints[i];
    if (j.parent < 0) {
      p.rotation[i] = local[i];
      p.position[i] = root_position;
    } else {
      const size_t q = size_t(j.parent);
      p.rotation[i] = mul(p.rotation[q], local[i]);
      p.position[i] = p.position[q] + rotate(p.rotation[q], j.offset);
    }
  }
  return p;
}

void pose_to_channels(const BvhSkeleton& sk, const std::vector<Mat3>& local, const Vec3& root_position, float* out) {
  for (size_t i = 0; i < sk.joints.size(); ++i) {
    const BvhJoint& j = sk.joints[i];
    if (j.channels.empty()) continue;
    const Vec3 e = matrix_to_euler(j.rotation_order(), local[i]);
    const Vec3 pos = j.parent < 0 ? root_position : j.offset;
    int n = 0;
    for (size_t k = 0; k < j.channels.size(); ++k) {
      const Channel c = j.channels[k];
      out[j.first_channel + int(k)] = c <= Channel::Zposition ? float(pos[size_t(int(c))]) : float(e[size_t(n++)]);
    }
  }
}

namespace {

void put3(std::ostream& os, const Vec3& v) {
  char buf[128];
  std::snprintf(buf, sizeof buf, "%.6f %.6f %.6f", v[0], v[1], v[2]);
  os << buf;
}

void write_joint(std::ostream& os, const BvhSkeleton& sk, int id, int depth) {
  const BvhJoint& j = sk.joints[size_t(id)];
  const std::string ind(size_t(depth), '\t');
  os << ind << (j.parent < 0 ? "ROOT " : "JOINT ") << j.name << "\n" << ind << "{\n" << ind << "\tOFFSET ";
  put3(os, j.offset);
  os << "\n";
  if (!j.channels.empty()) {
    os << ind << "\tCHANNELS " << j.channels.size();
    for (Channel c : j.channels) os << " " << channel_name(c);
    os << "\n";
  }
  for (int c : j.children) write_joint(os, sk, c, depth + 1);
  if (j.has_end_site) {
    os << ind << "\tEnd Site\n" << ind << "\t{\n" << ind << "\t\tOFFSET ";
    put3(os, j.has_end_site ? j.end_site : Vec3{0, 0, 0});
    os << "\n" << ind << "\t}\n";
  }
  os << ind << "}\n";
}

}  // namespace

void write_bvh(std::ostream& os, const BvhSkeleton& sk, const float* values, int64_t n_frames, double frame_time) {
  write_bvh_header(os, sk, n_frames, frame_time);
  write_bvh_frames(os, sk, values, n_frames);
}

void write_bvh_header(std::ostream& os, const BvhSkeleton& sk, int64_t n_frames, double frame_time) {
  require(!sk.joints.empty() && n_frames > 0, "bvh", "no motion to write");
  require(frame_time > 0 && std::isfinite(frame_time), "bvh", "the frame time must be positive");
  os << "HIERARCHY\n";
  write_joint(os, sk, 0, 0);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.8f", frame_time);
  os << "MOTION\nFrames: " << n_frames << "\nFrame Time: " << buf << "\n";
}

void write_bvh_frames(std::ostream& os, const BvhSkeleton& sk, const float* values, int64_t n_frames) {
  require(!sk.joints.empty(), "bvh", "no skeleton");
  // A file lists the channels joint by joint in the order the hierarchy is written (depth-first).
  std::vector<int> order;
  std::function<void(int)> dfs = [&](int id) {
    order.push_back(id);
    for (int c : sk.joints[size_t(id)].children) dfs(c);
  };
  dfs(0);
  std::string line;
  char num[48];
  for (int64_t t = 0; t < n_frames; ++t) {
    line.clear();
    const float* v = values + t * sk.n_channels;
    for (int id : order) {
      const BvhJoint& j = sk.joints[size_t(id)];
      for (size_t k = 0; k < j.channels.size(); ++k) {
        // Six decimals: what mocap tools write, and below any visible difference (1e-6 degree or unit).
        const int n = std::snprintf(num, sizeof num, line.empty() ? "%.6f" : " %.6f", double(v[j.first_channel + int(k)]));
        line.append(num, size_t(n));
      }
    }
    line.push_back('\n');
    os.write(line.data(), std::streamsize(line.size()));
  }
}

void write_bvh_file(const std::string& path, const BvhSkeleton& sk, const float* values, int64_t n_frames,
                    double frame_time) {
  write_file_atomic(path, [&](std::ostream& os) { write_bvh(os, sk, values, n_frames, frame_time); });
}

}  // namespace ha2g::motion
