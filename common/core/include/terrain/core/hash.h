#pragma once
// Stable 64-bit FNV-1a hash of bytes: the same value on every run, build and host (unlike
// std::hash), for ids that cross processes (service instance ids, request-to-replica routing).
#include <cstdint>
#include <string_view>

namespace terrain {

inline uint64_t Fnv1a64(std::string_view bytes) {
  uint64_t hash = 14695981039346656037ULL;  // FNV offset basis
  for (unsigned char c : bytes) {
    hash ^= c;
    hash *= 1099511628211ULL;  // FNV prime
  }
  return hash;
}

}  // namespace terrain
