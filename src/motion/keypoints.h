// The keypoint vocabulary shared by the importers, joint maps and retargeting: names of the keypoints a
// source can provide (TED-Expressive's 43 plus TED Gesture's head top) and the axes of each skeleton.
#pragma once
#include <string>
#include <vector>

#include "motion/rotation.h"
#include "skeleton/skeleton.h"

namespace ha2g::motion {

// Every keypoint name a joint map may assign: the TED-Expressive joint names in order, then "head"
// (TED Gesture's head top). TED Gesture's other joints share TED-Expressive's names.
const std::vector<std::string>& keypoint_names();
int keypoint_index(const std::string& name);  // into keypoint_names(); −1 when unknown

// Converters work in one body frame, the camera frame of ExPose and TED-Expressive: x = the subject's
// left (image right), y = down, z = away from the camera (the subject faces −z). A skeleton's dataset
// axes are that frame turned by this rotation: the identity for TED-Expressive; for TED Gesture a half
// turn about y (its mean directions put the nose at +z and joints 4–6 at −x, i.e. the published data
// faces +z; inferred from constants.json like DESIGN §3.2's left/right reading).
Mat3 camera_to_dataset(const Skeleton& sk);

// In place on T×J×3 values: p ← scale · rot · (p − keypoint 0 of the first frame), so a clip starts at the
// origin and keeps its own translation.
void transform_keypoints(std::vector<float>& kp, const Mat3& rot, double scale);

}  // namespace ha2g::motion
