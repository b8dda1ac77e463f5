// Parity checkers for the audio area (placeholder until implemented: reports SKIP).
#include "parity/checks.h"

namespace ha2g::parity {
void check_librosa_audio(const Fixture&, Report& r) { r.skip("librosa_audio"); }
void check_librosa_filters(const Fixture&, Report& r) { r.skip("librosa_filters"); }
}  // namespace ha2g::parity
