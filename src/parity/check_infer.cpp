// Parity checkers for the infer area (placeholder until implemented: reports SKIP).
#include "parity/checks.h"

namespace ha2g::parity {
void check_long_audio(const Fixture&, Report& r) { r.skip("long_audio"); }
}  // namespace ha2g::parity
