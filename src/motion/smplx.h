// SMPL-X motion (BEAT2 / EMAGE / AMASS-style .npz of axis-angle poses): reading, the rest skeleton
// (built in, or from the user's SMPLX_*.npz model and the clip's betas) and forward kinematics to the
// keypoints of our skeletons.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "io/npz.h"
#include "motion/rotation.h"
#include "skeleton/skeleton.h"

namespace ha2g::motion {

constexpr int kSmplxJoints = 55;
constexpr int kSmplxLandmarks = 6;  // nose, right eye, left eye, right ear, left ear, head top

struct SmplxSkeleton {
  std::array<int, kSmplxJoints> parents{};
  std::array<Vec3, kSmplxJoints> offsets{};       // metres, from the parent in its rest frame (SMPL-X axes, y up)
  std::array<Vec3, kSmplxLandmarks> landmarks{};  // rigid points in the head (joint 15) frame
  std::string origin;                             // what it was made from (for reports)
};

// The rest skeleton of ../shared/ha2g/smplx_rest_skeleton.json (55 offsets and the 5 face landmarks of one
// real ExPose frame, copied into smplx_tables.cpp), plus a head-top point (0, 0.17, 0.03) m in the head
// frame: our estimate, for TED Gesture's "head" keypoint only.
const SmplxSkeleton& smplx_rest_skeleton();

// The rest skeleton of an SMPL-X model file (SMPLX_NEUTRAL/MALE/FEMALE .npz from the SMPL-X site:
// `v_template`, `shapedirs`, `J_regressor`, `kintree_table`) shaped by `betas`: joints = J_regressor ·
// (v_template + shapedirs · betas); the face landmarks are SMPL-X vertices 9120, 9929, 9448, 616, 6 (the
// ones ExPose reports) relative to the head joint. Uses min(len(betas), shape components) betas
// (shape components: 300 of a 400-column shapedirs, 10 of a 20-column one, else all).
SmplxSkeleton smplx_skeleton_from_model(const std::string& model_path, const std::vector<float>& betas);

struct SmplxMotion {
  int64_t n_frames = 0;
  std::vector<float> poses;  // T×165 axis-angle (55 joints × 3)
  std::vector<float> trans;  // T×3, metres (zeros when the file has none)
  std::vector<float> betas;
  double fps = 0;            // `mocap_frame_rate` / `mocap_framerate`; 0 when absent
  std::string gender, model;
};

// Reads a BEAT2/EMAGE/AMASS SMPL-X .npz. Validates names, shapes, dtypes, finiteness and ranges; pickled
// members are refused (never unpickled); every problem is one ha2g::Error naming the file.
SmplxMotion read_smplx_npz(const std::string& path);
SmplxMotion parse_smplx_npz(const NpzReader& npz);

// Global orientation convention of the poses. `y_up`: SMPL-X's own world (BEAT2, EMAGE, AMASS), turned
// to the camera frame by diag(1, −1, −1) on the root; `camera`: already in the camera frame (ExPose).
enum class SmplxWorld { y_up, camera };
SmplxWorld parse_smplx_world(const std::string& s);  // "y_up" | "camera"

// Forward kinematics → keypoints of `sk` (T × J × 3 floats) in its dataset axes, metres, keypoint 0 of the
// first frame at the origin, with the clip's `trans`. TED-Expressive: joints 9, 12, 16–21, 25–54 and the
// five face landmarks; TED Gesture: spine3, neck, nose, head top, left and right shoulder/elbow/wrist.
std::vector<float> smplx_to_keypoints(const SmplxMotion& m, const SmplxSkeleton& s, const Skeleton& sk,
                                      SmplxWorld world = SmplxWorld::y_up);

}  // namespace ha2g::motion
