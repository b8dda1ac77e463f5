// Parity checkers for the model area (placeholder until implemented: reports SKIP).
#include "parity/checks.h"

namespace ha2g::parity {
void check_audio_encoder(const Fixture&, Report& r) { r.skip("audio_encoder"); }
void check_text_encoder(const Fixture&, Report& r) { r.skip("text_encoder"); }
void check_generator_levels(const Fixture&, Report& r) { r.skip("generator_levels"); }
void check_cascade(const Fixture&, Report& r) { r.skip("cascade"); }
void check_discriminator(const Fixture&, Report& r) { r.skip("discriminator"); }
void check_motion_ae(const Fixture&, Report& r) { r.skip("motion_ae"); }
}  // namespace ha2g::parity
