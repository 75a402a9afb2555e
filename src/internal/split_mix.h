// SplitMix64 (Steele, Lea and Flood 2014), the mixing step that turns
// counters and hashes into well-spread 64-bit seeds for std::mt19937_64.
#ifndef MAGCAL_INTERNAL_SPLIT_MIX_H_
#define MAGCAL_INTERNAL_SPLIT_MIX_H_

#include <cstdint>

namespace magcal::internal {

inline std::uint64_t SplitMix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

}  // namespace magcal::internal

#endif  // MAGCAL_INTERNAL_SPLIT_MIX_H_
