#pragma once
// FNV-1a, 64 bit: the hash of stylecast wherever a value must be stable across runs,
// platforms and compilers (train/test splits by file name, content fingerprints), which
// std::hash does not promise.
#include <cstdint>
#include <string_view>

namespace stylecast {

inline constexpr std::uint64_t kFnv1a64Offset = 14695981039346656037ull;

/// FNV-1a 64 of `bytes`, continuing from `state` (pass a previous result to hash in chunks).
constexpr std::uint64_t fnv1a64(std::string_view bytes, std::uint64_t state = kFnv1a64Offset) {
  for (const char c : bytes) {
    state ^= static_cast<unsigned char>(c);
    state *= 1099511628211ull;
  }
  return state;
}

}  // namespace stylecast
