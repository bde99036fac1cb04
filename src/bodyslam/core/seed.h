// Deterministic seed derivation: every random draw in the project that must be reproducible from
// (seed, step, item) gets its engine seed from here, so there is no RNG state to checkpoint.
#pragma once

#include <cstdint>

namespace bodyslam {

// SplitMix64 finaliser (Steele, Lea & Flood 2014).
inline uint64_t SplitMix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// A well-mixed seed for the pair (a, b) under `seed`.
inline uint64_t MixSeed(uint64_t seed, int64_t a, int64_t b) {
  return SplitMix64(SplitMix64(SplitMix64(seed) ^ static_cast<uint64_t>(a)) ^
                    static_cast<uint64_t>(b));
}

}  // namespace bodyslam
