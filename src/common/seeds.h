// Derived random streams: each kind of random draw (validation, evaluation, ...) gets its own generator
// seeded from the user's seed, the stream and an index (e.g. the epoch), so streams never share numbers,
// a validation never shifts the training draws, and every stream is reproducible on its own.
#pragma once
#include <cstdint>

namespace ha2g {

enum class SeedStream : uint64_t {
  kValidation = 1,  // training-time validation: speakers and ε of each epoch's pass
  kEvaluation = 2,  // `ha2g evaluate`: speakers and ε of every window
  kStudy = 3,       // `ha2g study make`: clip choice, method placement, clip order, generation draws
};

// splitmix64 over (seed, stream, index): well-mixed, platform-independent.
constexpr uint64_t derive_seed(uint64_t seed, SeedStream stream, uint64_t index = 0) {
  auto mix = [](uint64_t z) {
    z += 0x9E3779B97F4A7C15ULL;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  };
  return mix(mix(mix(seed) ^ static_cast<uint64_t>(stream)) ^ index);
}

}  // namespace ha2g
