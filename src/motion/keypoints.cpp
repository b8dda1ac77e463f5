// Keypoint names and axes shared by the motion converters (see keypoints.h).
#include "motion/keypoints.h"

namespace ha2g::motion {

const std::vector<std::string>& keypoint_names() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n = ted_expressive().joint_names;
    n.push_back("head");
    return n;
  }();
  return names;
}

int keypoint_index(const std::string& name) {
  const auto& n = keypoint_names();
  for (size_t i = 0; i < n.size(); ++i)
    if (n[i] == name) return int(i);
  return -1;
}

Mat3 camera_to_dataset(const Skeleton& sk) {
  if (sk.name == "ted_gesture") return {{{-1, 0, 0}, {0, 1, 0}, {0, 0, -1}}};
  return identity3();
}

void transform_keypoints(std::vector<float>& kp, const Mat3& rot, double scale) {
  if (kp.size() < 3) return;
  const Vec3 origin{kp[0], kp[1], kp[2]};
  for (size_t i = 0; i + 2 < kp.size(); i += 3) {
    const Vec3 p = rotate(rot, Vec3{kp[i] - origin[0], kp[i + 1] - origin[1], kp[i + 2] - origin[2]});
    for (int k = 0; k < 3; ++k) kp[i + size_t(k)] = float(scale * p[size_t(k)]);
  }
}

}  // namespace ha2g::motion
