#include "bodyslam/sim/noise.h"

#include <numeric>

namespace bodyslam::sim {

uint64_t MixSeed(uint64_t a, uint64_t b, uint64_t c) {
  SplitMix64 rng(a ^ 0xD1B54A32D192ED03ull);
  uint64_t h = rng.Next() ^ (b * 0xAEF17502108EF2D9ull);
  SplitMix64 rng2(h);
  h = rng2.Next() ^ (c * 0x9FB21C651E98DF25ull);
  SplitMix64 rng3(h);
  return rng3.Next();
}

GradientNoise3::GradientNoise3(uint64_t seed) {
  std::array<uint8_t, 256> p;
  std::iota(p.begin(), p.end(), 0);
  SplitMix64 rng(seed);
  for (int i = 255; i > 0; --i) {  // Fisher-Yates
    const int j = static_cast<int>(rng.Next() % static_cast<uint64_t>(i + 1));
    std::swap(p[i], p[j]);
  }
  for (int i = 0; i < 512; ++i) perm_[i] = p[i & 255];
}

namespace {
inline double Fade(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }
inline double Lerp(double t, double a, double b) { return a + t * (b - a); }
// Dot product of (x, y, z) with one of Perlin's 12 edge gradients (plus 4 repeats).
inline double Grad(int hash, double x, double y, double z) {
  const int h = hash & 15;
  const double u = h < 8 ? x : y;
  const double v = h < 4 ? y : (h == 12 || h == 14 ? x : z);
  return ((h & 1) ? -u : u) + ((h & 2) ? -v : v);
}
}  // namespace

double GradientNoise3::operator()(double x, double y, double z) const {
  const double fx = std::floor(x), fy = std::floor(y), fz = std::floor(z);
  const int X = static_cast<int>(static_cast<int64_t>(fx) & 255);
  const int Y = static_cast<int>(static_cast<int64_t>(fy) & 255);
  const int Z = static_cast<int>(static_cast<int64_t>(fz) & 255);
  x -= fx;
  y -= fy;
  z -= fz;
  const double u = Fade(x), v = Fade(y), w = Fade(z);
  const auto& p = perm_;
  const int A = p[X] + Y, AA = p[A] + Z, AB = p[A + 1] + Z;
  const int B = p[X + 1] + Y, BA = p[B] + Z, BB = p[B + 1] + Z;
  const double r =
      Lerp(w,
           Lerp(v, Lerp(u, Grad(p[AA], x, y, z), Grad(p[BA], x - 1, y, z)),
                Lerp(u, Grad(p[AB], x, y - 1, z), Grad(p[BB], x - 1, y - 1, z))),
           Lerp(v, Lerp(u, Grad(p[AA + 1], x, y, z - 1), Grad(p[BA + 1], x - 1, y, z - 1)),
                Lerp(u, Grad(p[AB + 1], x, y - 1, z - 1), Grad(p[BB + 1], x - 1, y - 1, z - 1))));
  return r;  // improved Perlin noise stays within about [-1, 1]
}

double GradientNoise3::Fbm(double x, double y, double z, int octaves, double gain) const {
  double sum = 0, amplitude = 1, norm = 0;
  for (int i = 0; i < octaves; ++i) {
    // Offsets decorrelate the octaves' lattices (all share the permutation).
    sum += amplitude * (*this)(x + 17.3 * i, y - 9.1 * i, z + 5.7 * i);
    norm += amplitude;
    amplitude *= gain;
    x *= 2.0;
    y *= 2.0;
    z *= 2.0;
  }
  return sum / norm;
}

}  // namespace bodyslam::sim
