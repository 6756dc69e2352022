// Seed mixing shared by every component that derives RNG streams from a run seed.
#ifndef RGMT_COMMON_UTIL_RANDOM_H_
#define RGMT_COMMON_UTIL_RANDOM_H_

#include <cstdint>

namespace rgmt {

// SplitMix64's finaliser: a well-spread 64-bit value of `x`, so that nearby seeds
// (run seed + env index) give unrelated mt19937_64 streams.
inline uint64_t SplitMix64(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

}  // namespace rgmt

#endif  // RGMT_COMMON_UTIL_RANDOM_H_
