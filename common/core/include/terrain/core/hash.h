#pragma once
// Stable 64-bit FNV-1a hash of bytes: the same value on every run, build and host (unlike
// std::hash), for ids that cross processes (service instance ids, request-to-replica routing)
// and content digests of maps (`terrain digest`: replayed run == live run).
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string_view>
#include <type_traits>

namespace terrain {

// Incremental FNV-1a 64: Add bytes or plain values (their object representation, so floats
// hash by bit pattern: 0.0 and -0.0 differ, every NaN payload is its own value).
class Fnv1a64Hasher {
 public:
  void AddBytes(const void* data, size_t size) {
    const unsigned char* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < size; ++i) {
      hash_ ^= p[i];
      hash_ *= 1099511628211ULL;  // FNV prime
    }
  }
  template <typename T>
  void Add(const T& value) {
    static_assert(std::is_trivially_copyable<T>::value && !std::is_pointer<T>::value,
                  "hash plain values only");
    AddBytes(&value, sizeof(T));
  }
  uint64_t value() const { return hash_; }

 private:
  uint64_t hash_ = 14695981039346656037ULL;  // FNV offset basis
};

inline uint64_t Fnv1a64(std::string_view bytes) {
  Fnv1a64Hasher h;
  h.AddBytes(bytes.data(), bytes.size());
  return h.value();
}

}  // namespace terrain
