// Deterministic random numbers and procedural noise for the synthetic renderer.
//
// Everything here is a pure function of a seed, so a sequence rendered twice with the same seed
// is bit-identical whatever the thread count (the standard library's distributions are
// implementation-defined, so they are not used).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>

namespace bodyslam::sim {

// SplitMix64 (Steele, Lea & Flood 2014): a small, fast, well-mixed generator.
class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed) : state_(seed) {}
  uint64_t Next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1) with 53 random bits.
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Standard normal (Box-Muller; one value per call).
  double Gaussian() {
    const double u1 = 1.0 - Uniform();  // (0, 1]
    const double u2 = Uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
  }

 private:
  uint64_t state_;
};

// Mixes several integers into one seed (for per-frame / per-row streams).
uint64_t MixSeed(uint64_t a, uint64_t b, uint64_t c = 0);

// Improved Perlin gradient noise in 3D with a seeded permutation; values in about [-1, 1],
// zero at lattice points, smooth (C2) everywhere; lattice spacing 1.
class GradientNoise3 {
 public:
  explicit GradientNoise3(uint64_t seed);
  double operator()(double x, double y, double z) const;
  // Fractal sum of `octaves` octaves (frequency x2, amplitude x gain per octave), normalised so
  // that the result stays in about [-1, 1].
  double Fbm(double x, double y, double z, int octaves, double gain = 0.5) const;

 private:
  std::array<uint8_t, 512> perm_;
};

}  // namespace bodyslam::sim
