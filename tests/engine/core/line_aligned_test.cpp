// LineVector's contract: every block starts on a cache line, through growth, copies and moves,
// which System's range bounds rely on (a range starting at a multiple of 8 particles starts a
// line of every column).
#include "engine/core/line_aligned.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <utility>

namespace segscale::core {
namespace {

bool starts_line(const void* q) {
  return reinterpret_cast<std::uintptr_t>(q) % kCacheLine == 0;
}

TEST(LineVector, EveryBlockStartsOnACacheLine) {
  LineVector<double> v;
  for (int i = 0; i < 5000; ++i) {
    v.push_back(i);
    ASSERT_TRUE(starts_line(v.data())) << "after " << i + 1 << " elements";
  }
  const LineVector<double> copy = v;
  EXPECT_TRUE(starts_line(copy.data()));
  EXPECT_EQ(copy, v);
  LineVector<double> moved = std::move(v);
  EXPECT_TRUE(starts_line(moved.data()));
  moved.assign(3, 1.5);
  moved.shrink_to_fit();
  EXPECT_TRUE(starts_line(moved.data()));
  // Small blocks too: malloc gives 16 bytes, so a one-element block is the likeliest miss.
  for (int k = 0; k < 64; ++k) {
    LineVector<char> c(1);
    EXPECT_TRUE(starts_line(c.data()));
  }
}

}  // namespace
}  // namespace segscale::core
