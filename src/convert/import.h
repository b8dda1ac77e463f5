// Import of published checkpoints into our files: a HA2G generator checkpoint (gen_dict_1..L, audio_dict,
// text_dict, dis_dict) or a baseline's (gen_dict, dis_dict, the vocabularies; kind from args.model) → our
// model file (modelfile/model_file.h); an FGD network checkpoint (gen_dict only: TED-Expressive's MotionAE or,
// pose_dim 27, TED Gesture's gesture_autoencoder_checkpoint_best.bin EmbeddingNet) → our FGD-net file.
// Published names map 1:1 after prefixing (gen_dict_k → gk., audio_dict → audio., text_dict → text.,
// dis_dict → dis., a baseline's gen_dict → gen.); the weight-norm aliases net.0/net.4 are verified to share storage with
// conv1/conv2 and dropped (DESIGN §11). Config from `args`, vocabularies from the Vocab objects.
#pragma once
#include <map>
#include <string>

#include "convert/published.h"
#include "model/config.h"
#include "model/weights.h"

namespace ha2g::convert {

struct ImportOptions {
  // "ha2g" (generator checkpoint), "baseline" (a baseline's checkpoint), "ae" (FGD autoencoder), "auto" (by its keys)
  std::string kind = "auto";
  // DESIGN §12: the published loader leaves every generator level with gen_dict_6's (the last level's) word
  // embedding; true reproduces that (default), false keeps each level's own embedding.
  bool shared_word_embedding = true;
  bool include_discriminator = true;  // write dis.* too (training can resume from it)
  bool float16 = false;               // store floating tensors as F16
  bool quiet = false;
};

// "ha2g", "baseline" (gen_dict with the vocabularies) or "ae" (gen_dict alone) for the checkpoint's keys
// (Error when none fits).
std::string detect_kind(const PublishedCheckpoint& ck);

// ModelConfig from the checkpoint's args (published keys; anything unknown to our config is listed in
// `unmapped`), pose_dim (→ dataset), vocabulary sizes and the number of levels. Quirk switches at their
// published defaults except shared_word_embedding = opts.shared_word_embedding.
ModelConfig config_from_published(const PublishedCheckpoint& ck, const ImportOptions& opts,
                                  std::vector<std::string>* unmapped = nullptr);

// Our state-dict names (audio.*, g1.*, text.*, dis.*) → tensors, aliases dropped after the alias check, the
// shared-embedding quirk applied. Error when a published tensor is neither mapped nor a verified alias.
StateDict map_generator_state(const PublishedCheckpoint& ck, const ImportOptions& opts);

struct ImportSummary {
  std::string kind;           // "ha2g" | "baseline" | "ae"
  int64_t tensors = 0;        // written
  int64_t aliases_dropped = 0;
  int64_t values = 0;         // numbers written
  std::vector<std::string> unmapped_args;
};

// Reads `in`, converts, checks every tensor against the model built from the config (names, shapes,
// finiteness) and writes `out` atomically. Nothing is written on any Error.
ImportSummary import_checkpoint(const std::string& in, const std::string& out, const ImportOptions& opts = {});

}  // namespace ha2g::convert
