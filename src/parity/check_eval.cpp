// Parity checkers for the eval area (placeholder until implemented: reports SKIP).
#include "parity/checks.h"

namespace ha2g::parity {
void check_frechet(const Fixture&, Report& r) { r.skip("frechet"); }
void check_diversity(const Fixture&, Report& r) { r.skip("diversity"); }
void check_bc_motion(const Fixture&, Report& r) { r.skip("bc_motion"); }
}  // namespace ha2g::parity
