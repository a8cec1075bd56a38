// An allocator whose blocks start on a cache line (64 bytes), for arrays that threads write in
// contiguous ranges: with every array starting on a line and every range boundary a multiple
// of a line's elements, no line holds two threads' elements, so no line moves between cores
// while both write (see System::bounds_). Aligned, the step's vectorised passes also never
// load a vector across two lines (malloc's 16-byte alignment split every other AVX2 load and
// every AVX-512 one): the particle columns on it ran one thread 1.052x (paper L2, 6 paired
// rounds, 6 won) and two threads, with the ranges' bounds on lines too, 1.050x (10, 10 won).
#pragma once

#include <cstddef>
#include <new>
#include <vector>

namespace segscale::core {

inline constexpr std::size_t kCacheLine = 64;

template <class T>
struct LineAligned {
  using value_type = T;
  LineAligned() = default;
  template <class U>
  LineAligned(const LineAligned<U>&) noexcept {}
  // Whole lines: no other block starts in a block's last line.
  static std::size_t bytes(std::size_t n) {
    return (n * sizeof(T) + kCacheLine - 1) / kCacheLine * kCacheLine;
  }
  T* allocate(std::size_t n) {
    if (n > (std::size_t(-1) - kCacheLine) / sizeof(T)) throw std::bad_array_new_length();
    return static_cast<T*>(::operator new(bytes(n), std::align_val_t(kCacheLine)));
  }
  void deallocate(T* q, std::size_t n) noexcept {
    ::operator delete(q, bytes(n), std::align_val_t(kCacheLine));
  }
  template <class U>
  bool operator==(const LineAligned<U>&) const noexcept {
    return true;
  }
};

// A column of per-particle values whose first element starts a cache line.
template <class T>
using LineVector = std::vector<T, LineAligned<T>>;

}  // namespace segscale::core
