// The options of every baseline network from a ModelConfig: sizes (published literals as the config's
// defaults) and the quirk switches. The one place that maps config keys onto the baselines' modules.
#pragma once
#include "baselines/embedding_net.h"
#include "baselines/seq2seq.h"
#include "baselines/speech2gesture.h"
#include "baselines/trimodal.h"
#include "model/config.h"

namespace ha2g {

Seq2SeqOptions seq2seq_options(const ModelConfig& cfg);
Speech2GestureOptions speech2gesture_options(const ModelConfig& cfg);
// mode Random = the Joint Embedding baseline; Pose = the TED Gesture FGD network.
EmbeddingNetOptions embedding_net_options(const ModelConfig& cfg, EmbedMode mode);
// The FGD feature network of an AeConfig: `net: auto` is the dataset's published one (TED Gesture:
// EmbeddingNet in pose mode; TED-Expressive: MotionAE). The EmbeddingNet's options (feature size 32 as published).
FgdNet fgd_net_kind(const AeConfig& cfg);
EmbeddingNetOptions fgd_embedding_options(const AeConfig& cfg);
TrimodalGenerator make_trimodal_generator(const ModelConfig& cfg);
Discriminator make_trimodal_discriminator(const ModelConfig& cfg);

}  // namespace ha2g
