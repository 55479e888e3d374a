// Stateless, seeded random numbers for the simulator: every value is a pure function of
// (seed, stream, indices), so any frame or tick can be reproduced without replaying the past.
#pragma once

#include <cmath>
#include <cstdint>

namespace mcl::sim::detail {

// SplitMix64 finalizer: a good 64-bit mix.
inline uint64_t mix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ull;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ull;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebull;
  return x ^ (x >> 31);
}

inline uint64_t hash(uint64_t seed, uint64_t stream, uint64_t a, uint64_t b) {
  return mix64(mix64(mix64(seed ^ (stream << 48)) ^ a) ^ (b + 0x632be59bd9b4e019ull));
}

// Uniform in (0, 1).
inline double uniform01(uint64_t h) { return (static_cast<double>(h >> 11) + 0.5) / 9007199254740992.0; }

// Standard normal (Box-Muller on two hashed uniforms).
inline double gaussian(uint64_t seed, uint64_t stream, uint64_t a, uint64_t b) {
  const double u1 = uniform01(hash(seed, stream, a, b));
  const double u2 = uniform01(hash(seed, stream ^ 0xabcdu, a, b));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}

// Uniform integer in [-n, n].
inline int64_t uniform_int(uint64_t seed, uint64_t stream, uint64_t a, uint64_t b, int n) {
  return static_cast<int64_t>(hash(seed, stream, a, b) % static_cast<uint64_t>(2 * n + 1)) - n;
}

}  // namespace mcl::sim::detail
