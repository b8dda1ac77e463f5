// A generated (or loaded) gesture sequence and its file formats: gestures.json, gestures.npy.
#pragma once
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <ostream>
#include <string>

#include "skeleton/skeleton.h"

namespace ha2g {

// One motion: T frames of a skeleton at `fps`. All tensors are CPU float32.
struct Motion {
  const Skeleton* skeleton = nullptr;
  double fps = 15.0;
  torch::Tensor normalized;  // (T, 3B) model-space vectors d − mean_dir_vec; undefined when loaded from keypoints
  torch::Tensor dir_vec;     // (T, 3B) raw vectors = normalized + mean_dir_vec (not unit length); may be undefined
  torch::Tensor keypoints;   // (T, J, 3), joint 0 at the origin, y down
  nlohmann::json info;       // free-form "model" / "settings" / "audio" blocks written into gestures.json

  int64_t n_frames() const { return keypoints.defined() ? keypoints.size(0) : 0; }
};

// How keypoints are built from the raw vectors. `published`: child = parent + length·v with v = out + mean
// as given (convert_dir_vec_to_pose; bone lengths vary). `rigid`: v is normalized first, so every frame has
// the table's bone lengths (what the BVH export always uses).
enum class BoneLengths { published, rigid };
BoneLengths parse_bone_lengths(const std::string& s);  // "published" | "rigid"; Error otherwise
const char* bone_lengths_name(BoneLengths b);

// Builds a Motion from normalized vectors (T, 3B) (the model's output).
Motion motion_from_normalized(const torch::Tensor& normalized, const Skeleton& sk, double fps = 15.0,
                              BoneLengths lengths = BoneLengths::published);
// Unit bone directions (T, B, 3) of a motion: normalize(dir_vec) when available, else from the keypoints.
torch::Tensor unit_directions(const Motion& m);

// gestures.json: {"format": "ha2g-gestures", "version": 1, "fps", "n_frames", "skeleton", "joint_names",
// "bones": [[parent, child, length]...], "keypoints": T×J×3, "dir_vec_normalized": T×3B, "dir_vec": T×3B,
// plus m.info's keys}. Streamed (no JSON DOM of the frames), atomic.
void write_motion_json(const std::string& path, const Motion& m);
// A tensor as nested JSON arrays of float32 numbers, each the shortest decimal that reads back to the same
// float (non-finite values as null): the number format of gestures.json, also used by the server's streams.
void write_json_array(std::ostream& os, const torch::Tensor& t);
// The same without the outer brackets: the rows of dimension 0, comma-separated (a streamed array's part).
void write_json_rows(std::ostream& os, const torch::Tensor& t);
// gestures.json up to its frame arrays: the metadata object, still open (no closing brace or comma).
std::string motion_json_head(const Skeleton& sk, double fps, int64_t n_frames, const nlohmann::json& info);
// gestures.npy: keypoints (T, J, 3) float32, atomic.
void write_motion_npy(const std::string& path, const Motion& m);

// Reads gestures.json (ours) or an .npy of keypoints (T, J, 3) / (T, 3J), or of normalized vectors
// (T, 3B) / (T, B, 3) as the model and datasets store them; a .bvh or SMPL-X .npz becomes TED-Expressive
// keypoints at its own frame rate (motion/convert.h, joint map detected). Validates every shape; Error naming `path`.
Motion load_motion(const std::string& path, BoneLengths lengths = BoneLengths::published);

}  // namespace ha2g
