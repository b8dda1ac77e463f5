// Joint maps: presets, the YAML format and resolution against a BVH hierarchy (see joint_map.h).
#include "motion/joint_map.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <map>
#include <set>

#include "common/atomic_file.h"
#include "common/error.h"
#include "motion/keypoints.h"

namespace ha2g::motion {
namespace {

// The face points of the presets are rigid points of the head joint. They follow the SMPL-X rest
// landmarks (smplx_rest_skeleton.json; forward 8–12 cm), mirrored to be symmetric, at the height of a
// head joint at the skull base (ZEGGS: Head 10 cm above Neck, HeadEnd 12 cm above Head): approximate —
// give a YAML map with your character's own points where the face matters.
const char* kFaceCm = R"(
  nose: {joint: HEAD, offset: [0.0, 1.0, 11.0]}
  right_eye: {joint: HEAD, offset: [-3.3, 4.0, 8.0]}
  left_eye: {joint: HEAD, offset: [3.3, 4.0, 8.0]}
  right_ear: {joint: HEAD, offset: [-7.2, 1.5, -1.2]}
  left_ear: {joint: HEAD, offset: [7.2, 1.5, -1.2]}
)";

// ZEGGS and BEAT v1 share joint names (BEAT adds metacarpals, e.g. RightHandIndex, and toe joints).
std::string mocap_style(const std::string& name, const std::string& comment) {
  std::string s = "# " + comment + "\nname: " + name +
                  "\nunits_per_metre: 100   # centimetres\nup: auto              # +y in these files\n"
                  "forward: auto         # +z in these files\njoints:\n"
                  "  spine: Spine3\n  neck: Neck\n  head: HeadEnd\n";
  for (const char* side : {"left", "right"}) {
    const std::string S = side[0] == 'l' ? "Left" : "Right";
    s += "  " + std::string(side) + "_shoulder: " + S + "Arm\n";
    s += "  " + std::string(side) + "_elbow: " + S + "ForeArm\n";
    s += "  " + std::string(side) + "_wrist: " + S + "Hand\n";
    for (const char* f : {"index", "middle", "pinky", "ring", "thumb"}) {
      std::string F = f;
      F[0] = char(std::toupper(F[0]));
      for (int k = 1; k <= 3; ++k)
        s += "  " + std::string(side) + "_" + f + std::to_string(k) + ": " + S + "Hand" + F + std::to_string(k) + "\n";
    }
  }
  std::string face = kFaceCm;
  for (size_t p; (p = face.find("HEAD")) != std::string::npos;) face.replace(p, 4, "Head");
  return s + face.substr(1);
}

std::string genea_map() {
  std::string s =
      "# GENEA 2022/2023 (Talking With Hands 16.2M) skeleton: b_* joints, twist joints in the arms (left at rest\n"
      "# between the mapped joints), thumb0 as the trapezium.\nname: genea\nunits_per_metre: 0     # auto\n"
      "up: auto\nforward: auto\njoints:\n  spine: b_spine3\n  neck: b_neck0\n  head: {joint: b_head, offset: [0.0, 12.0, 1.0]}\n";
  for (const char* side : {"l", "r"}) {
    const std::string lr = side[0] == 'l' ? "left" : "right";
    s += "  " + lr + "_shoulder: b_" + side + "_arm\n";
    s += "  " + lr + "_elbow: b_" + side + "_forearm\n";
    s += "  " + lr + "_wrist: b_" + side + "_wrist\n";
    for (const char* f : {"index", "middle", "pinky", "ring", "thumb"})
      for (int k = 1; k <= 3; ++k)
        s += "  " + lr + "_" + f + std::to_string(k) + ": b_" + side + "_" + f + std::to_string(k) + "\n";
  }
  std::string face = kFaceCm;
  for (size_t p; (p = face.find("HEAD")) != std::string::npos;) face.replace(p, 4, "b_head");
  return s + face.substr(1);
}

std::string ha2g_map() {
  std::string s =
      "# ha2g's own BVH export (render/bvh.h): one joint per keypoint, named like it; a TED-Expressive export\n"
      "# has no 'head', a TED Gesture one no fingers or eyes.\nname: ha2g\n"
      "units_per_metre: 100   # BvhOptions::scale\n"
      "# Fixed axes: its rest pose is the mean pose, whose spine leans (auto axes would tilt everything).\n"
      "up: +y\nforward: +z\nmissing_joints: ignore\njoints:\n";
  for (const auto& k : keypoint_names()) s += "  " + k + ": " + k + "\n";
  return s;
}

const std::map<std::string, std::string>& presets() {
  static const std::map<std::string, std::string> p = {
      {"beat", mocap_style("beat", "BEAT v1 (75 joints: Hips … Spine3, Neck, Neck1, Head, HeadEnd; fingers with metacarpals)")},
      {"zeggs", mocap_style("zeggs", "ZEGGS (75 joints: Hips … Spine3, Neck, Neck1, Head, HeadEnd; four joints per finger)")},
      {"genea", genea_map()},
      {"ha2g", ha2g_map()}};
  return p;
}

// Anchors and aliases make YAML graphs (a self-referencing alias crashes yaml-cpp's traversal): maps are
// small flat files, so they are refused outright.
void refuse_aliases(const std::string& text, const std::string& source) {
  bool in_comment = false, in_quote = false;
  char quote = 0;
  char prev = '\n';
  for (char c : text) {
    if (c == '\n') in_comment = false;
    if (in_comment) continue;
    if (in_quote) {
      if (c == quote) in_quote = false;
    } else if (c == '"' || c == '\'') {
      in_quote = true;
      quote = c;
    } else if (c == '#') {
      in_comment = true;
    } else if ((c == '&' || c == '*') && (prev == ' ' || prev == '\n' || prev == '\t' || prev == '[' || prev == ',' ||
                                          prev == '{' || prev == ':')) {
      fail(source, "YAML anchors and aliases are not supported in joint maps");
    }
    prev = c;
  }
}

// "+y", "-Z", "y" → unit axis; false otherwise.
bool parse_axis(std::string s, Vec3& v) {
  double sign = 1;
  if (!s.empty() && (s[0] == '+' || s[0] == '-')) {
    sign = s[0] == '-' ? -1 : 1;
    s = s.substr(1);
  }
  if (s.size() != 1) return false;
  const int a = std::tolower(static_cast<unsigned char>(s[0])) - 'x';
  if (a < 0 || a > 2) return false;
  v = {0, 0, 0};
  v[size_t(a)] = sign;
  return true;
}

}  // namespace

const std::vector<std::string>& joint_map_presets() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (const auto& [k, v] : presets()) n.push_back(k);
    return n;
  }();
  return names;
}

const std::string& joint_map_preset_yaml(const std::string& name) {
  auto it = presets().find(name);
  if (it == presets().end()) {
    std::string list;
    for (const auto& n : joint_map_presets()) list += (list.empty() ? "" : ", ") + n;
    fail("--bvh-map", "unknown joint map '" + name + "' (presets: " + list + "; or a YAML file)");
  }
  return it->second;
}

JointMap parse_joint_map(const std::string& text, const std::string& source) {
  require(text.size() <= (size_t(1) << 20), source, "a joint map larger than 1 MiB");
  refuse_aliases(text, source);
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    fail(source, std::string("not valid YAML: ") + e.what());
  }
  require(root.IsMap(), source, "a joint map must be a YAML mapping with a 'joints' mapping");
  JointMap m;
  m.name = source;
  try {
    for (auto it = root.begin(); it != root.end(); ++it) {
      const std::string key = it->first.as<std::string>();
      const YAML::Node& v = it->second;
      if (key == "name") {
        m.name = v.as<std::string>();
      } else if (key == "units_per_metre") {
        m.units_per_metre = v.as<double>();
        require(std::isfinite(m.units_per_metre) && m.units_per_metre >= 0 && m.units_per_metre <= 1e6, source,
                "'units_per_metre' must be 0 (auto) or a positive number");
      } else if (key == "up" || key == "forward") {
        const std::string s = v.as<std::string>();
        Vec3 a;
        require(s == "auto" || parse_axis(s, a), source, "'" + key + "' must be auto or an axis like +y or -z");
        (key == "up" ? m.up : m.forward) = s;
      } else if (key == "missing_joints") {
        const std::string v2 = v.as<std::string>();
        require(v2 == "error" || v2 == "ignore", source, "'missing_joints' must be error or ignore");
        m.ignore_missing = v2 == "ignore";
      } else if (key == "joints") {
        require(v.IsMap(), source, "'joints' must map keypoint names to BVH joints");
        std::set<std::string> seen;
        for (auto e = v.begin(); e != v.end(); ++e) {
          MapEntry me;
          me.keypoint = e->first.as<std::string>();
          if (keypoint_index(me.keypoint) < 0) {
            std::string list;
            for (const auto& n : keypoint_names()) list += (list.empty() ? "" : ", ") + n;
            fail(source, "unknown keypoint '" + me.keypoint + "' (keypoints: " + list + ")");
          }
          require(seen.insert(me.keypoint).second, source, "keypoint '" + me.keypoint + "' mapped twice");
          const YAML::Node& j = e->second;
          if (j.IsScalar()) {
            me.joint = j.as<std::string>();
          } else {
            require(j.IsMap() && j["joint"] && j["joint"].IsScalar(), source,
                    "keypoint '" + me.keypoint + "': expected a joint name or {joint: NAME, offset: [x, y, z]}");
            me.joint = j["joint"].as<std::string>();
            for (auto f = j.begin(); f != j.end(); ++f) {
              const std::string fk = f->first.as<std::string>();
              require(fk == "joint" || fk == "offset", source, "keypoint '" + me.keypoint + "': unknown field '" + fk + "'");
            }
            if (j["offset"]) {
              const YAML::Node& o = j["offset"];
              require(o.IsSequence() && o.size() == 3, source, "keypoint '" + me.keypoint + "': offset must be [x, y, z]");
              for (size_t c = 0; c < 3; ++c) {
                me.offset[c] = o[c].as<double>();
                require(std::isfinite(me.offset[c]) && std::fabs(me.offset[c]) < 1e6, source,
                        "keypoint '" + me.keypoint + "': offset out of range");
              }
              me.has_offset = true;
            }
          }
          require(!me.joint.empty() && me.joint.size() <= 256, source, "keypoint '" + me.keypoint + "': bad joint name");
          m.entries.push_back(me);
        }
      } else {
        fail(source, "unknown key '" + key + "' (expected name, units_per_metre, up, forward, missing_joints, joints)");
      }
    }
  } catch (const YAML::Exception& e) {
    fail(source, std::string("malformed joint map: ") + e.what());
  }
  require(!m.entries.empty(), source, "the joint map maps no keypoints ('joints' is missing or empty)");
  return m;
}

JointMap load_joint_map(const std::string& name_or_path) {
  if (presets().count(name_or_path)) {
    JointMap m = parse_joint_map(presets().at(name_or_path), "preset " + name_or_path);
    m.name = name_or_path;
    return m;
  }
  std::ifstream probe(name_or_path);
  if (!probe) joint_map_preset_yaml(name_or_path);  // unknown preset and no such file: the listing error
  return parse_joint_map(read_file(name_or_path, size_t(1) << 20), name_or_path);
}

std::string detect_joint_map(const BvhSkeleton& bvh) {
  auto has = [&](const char* n) { return bvh.find(n) >= 0; };
  if (has("spine") && has("neck") && has("left_wrist") && has("right_wrist")) return "ha2g";
  if (has("b_spine3") && has("b_l_wrist") && has("b_r_wrist")) return "genea";
  if (has("Spine3") && has("LeftHand") && has("RightHandMiddle1")) return has("RightHandIndex") ? "beat" : "zeggs";
  return "";
}

ResolvedMap resolve_joint_map(const JointMap& map, const BvhSkeleton& bvh, const std::string& src) {
  ResolvedMap r;
  r.name = map.name;
  const size_t K = keypoint_names().size();
  r.joint.assign(K, -1);
  r.offset.assign(K, Vec3{0, 0, 0});
  r.has_offset.assign(K, false);
  std::vector<std::string> missing;
  for (const auto& e : map.entries) {
    const int j = bvh.find(e.joint);
    if (j < 0) {
      if (!map.ignore_missing) missing.push_back(e.joint);
      continue;
    }
    const size_t k = size_t(keypoint_index(e.keypoint));
    r.joint[k] = j;
    r.offset[k] = e.offset;
    r.has_offset[k] = e.has_offset;
  }
  if (!missing.empty()) {
    std::string m;
    for (const auto& x : missing) m += (m.empty() ? "'" : ", '") + x + "'";
    fail(map.name, "joint" + std::string(missing.size() > 1 ? "s " : " ") + m + (missing.size() > 1 ? " are" : " is") +
                       " not in " + src + " (its joints: " + bvh.joint_list() + ")");
  }
  // The rest pose (all channels 0) fixes the character's axes and size.
  const Pose rest = forward_kinematics(bvh, nullptr);
  auto rest_point = [&](const char* name) -> Vec3 {
    const int k = keypoint_index(name);
    const int j = r.joint[size_t(k)];
    require(j >= 0, map.name, std::string("'auto' axes and units need '") + name + "' mapped");
    return rest.position[size_t(j)] + rotate(rest.rotation[size_t(j)], r.offset[size_t(k)]);
  };
  Vec3 up, fwd;
  const bool auto_up = !parse_axis(map.up, up), auto_fwd = !parse_axis(map.forward, fwd);
  if (auto_up || auto_fwd || map.units_per_metre <= 0) {
    const Vec3 spine = rest_point("spine"), neck = rest_point("neck");
    const double d = norm(neck - spine);
    require(d > 0, map.name, "the rest pose puts 'spine' and 'neck' at the same place");
    if (auto_up) up = normalized(neck - spine);
    if (auto_fwd) {
      const Vec3 across = rest_point("left_shoulder") - rest_point("right_shoulder");
      const Vec3 left = normalized(across - dot(across, up) * up);
      require(norm(across - dot(across, up) * up) > 0.05 * d, map.name,
              "cannot tell the facing direction: the rest shoulders are not side by side");
      fwd = cross(left, up);
    }
    // Metres, centimetres or millimetres, from a spine–neck distance of ~0.17 m.
    if (map.units_per_metre <= 0) r.metres_per_unit = d < 2 ? 1.0 : d < 200 ? 0.01 : 0.001;
  }
  if (map.units_per_metre > 0) r.metres_per_unit = 1.0 / map.units_per_metre;
  up = normalized(up);
  fwd = normalized(fwd - dot(fwd, up) * up);
  require(norm(fwd) > 0.5, map.name, "'up' and 'forward' must be different axes");
  const Vec3 left = cross(up, fwd);
  // Camera frame: x = the subject's left, y = down, z = behind the subject.
  r.bvh_to_camera = {{{left[0], left[1], left[2]}, {-up[0], -up[1], -up[2]}, {-fwd[0], -fwd[1], -fwd[2]}}};
  return r;
}

void require_complete(const ResolvedMap& map, const Skeleton& sk, const std::string& src) {
  std::string missing;
  for (const auto& n : sk.joint_names)
    if (!map.mapped(keypoint_index(n))) missing += (missing.empty() ? "" : ", ") + n;
  require(missing.empty(), map.name, "maps no joint of " + src + " to keypoints " + missing + " (needed for " + sk.name + ")");
}

}  // namespace ha2g::motion
