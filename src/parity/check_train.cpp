// Parity checkers for the train area (placeholder until implemented: reports SKIP).
#include "parity/checks.h"

namespace ha2g::parity {
void check_train_step(const Fixture&, Report& r) { r.skip("train_step"); }
}  // namespace ha2g::parity
