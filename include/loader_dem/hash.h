// FNV-1a, 64 bit: the one hash of the package (State::hash, the model
// fingerprint in checkpoints, the scene file's hash in summary.json).
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace loader_dem {

// FNV's published 64-bit offset basis.
constexpr uint64_t kFnvOffsetBasis = 14695981039346656037ull;
// The basis the state hash and the model fingerprint have always started
// from (the published one less its last digit). Kept: recorded state hashes
// and the fingerprints in checkpoint files were made with it.
constexpr uint64_t kStateHashBasis = 1469598103934665603ull;

struct Fnv1a {
  uint64_t h = kFnvOffsetBasis;
  explicit Fnv1a(uint64_t basis = kFnvOffsetBasis) : h(basis) {}
  void bytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t k = 0; k < n; ++k) {
      h ^= b[k];
      h *= 1099511628211ull;
    }
  }
  // The object's bytes (a number, a pair of indices).
  template <class T> void pod(const T& v) { bytes(&v, sizeof v); }
  // The element count, then the elements' bytes.
  template <class T> void vec(const std::vector<T>& v) {
    pod(v.size());
    if (!v.empty()) bytes(v.data(), v.size() * sizeof(T));
  }
};

}  // namespace loader_dem
