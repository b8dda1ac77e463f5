// The table of fixture kinds → checker functions used by `ha2g parity`.
#include <utility>

#include "parity/checks.h"

namespace ha2g::parity {
namespace {
const std::pair<const char*, CheckFn> kCheckers[] = {
    {"librosa_audio", check_librosa_audio},
    {"librosa_filters", check_librosa_filters},
    {"pose_convert", check_pose_convert},
    {"motion_filter", check_motion_filter},
    {"audio_encoder", check_audio_encoder},
    {"text_encoder", check_text_encoder},
    {"generator_levels", check_generator_levels},
    {"cascade", check_cascade},
    {"discriminator", check_discriminator},
    {"motion_ae", check_motion_ae},
    {"train_step", check_train_step},
    {"long_audio", check_long_audio},
    {"frechet", check_frechet},
    {"diversity", check_diversity},
    {"bc_motion", check_bc_motion},
    {"official_checkpoint", check_official_checkpoint},
    {"baseline_seq2seq", check_baseline_seq2seq},
    {"baseline_speech2gesture", check_baseline_speech2gesture},
    {"baseline_joint_embed", check_baseline_joint_embed},
    {"baseline_trimodal", check_baseline_trimodal},
    {"embedding_net_fgd", check_embedding_net_fgd},
};
}  // namespace

CheckFn find_checker(const std::string& kind) {
  for (const auto& [k, fn] : kCheckers)
    if (kind == k) return fn;
  return nullptr;
}

std::vector<std::string> supported_kinds() {
  std::vector<std::string> v;
  for (const auto& [k, fn] : kCheckers) v.push_back(k);
  return v;
}

}  // namespace ha2g::parity
