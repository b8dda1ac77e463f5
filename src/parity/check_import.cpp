// Parity checkers for the import area (placeholder until implemented: reports SKIP).
#include "parity/checks.h"

namespace ha2g::parity {
void check_official_checkpoint(const Fixture&, Report& r) { r.skip("official_checkpoint"); }
}  // namespace ha2g::parity
