// The DEM's shared geometry: the minimum image, wrapping into the cell, and the drift rounding
// whose sums do not depend on their order (which keeps the rebuild test, and so every result,
// the same for any split of the particles between threads).
#include "engine/dem/geometry.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <vector>

namespace segscale::dem {
namespace {

TEST(Geometry, MinimumImageAndWrapStayInTheCell) {
  const double L = 0.03;
  EXPECT_EQ(min_image(0.02, L), 0.02 - L);
  EXPECT_EQ(min_image(-0.02, L), -0.02 + L);
  EXPECT_EQ(min_image(0.01, L), 0.01);
  EXPECT_EQ(wrap(0.0, L), 0.0);
  EXPECT_EQ(wrap(L, L), 0.0);
  // A coordinate a rounding below 0: fmod gives L minus nothing, which must not stay at L.
  const double w = wrap(-1e-20, L);
  EXPECT_GE(w, 0.0);
  EXPECT_LT(w, L);
  EXPECT_DOUBLE_EQ(wrap(2.5 * L, L), 0.5 * L);
}

// Sums of drifts rounded by on_grid in any order, and in any split into partial sums added in
// any order, give the same bits: each value is a multiple of 2^-32 m, so every partial sum
// below 2^21 m is exact. 20,000 drifts of up to half a 3 cm cell (min_image's range), about
// the particles of the largest layer of a cell 60 times the paper's footprint; the same sums
// of the raw drifts differ between orders (checked below, so the test shows the rounding's
// effect, not the luck of one set of numbers).
TEST(Geometry, DriftsOnTheGridSumToTheSameBitsInAnyOrder) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.015, 0.015);
  std::vector<double> raw(20000), grid(raw.size());
  for (std::size_t i = 0; i < raw.size(); ++i) raw[i] = u(rng), grid[i] = on_grid(raw[i]);
  for (std::size_t i = 0; i < raw.size(); ++i) {
    // Rounded to the nearest multiple of 2^-32 m: off by at most half a step.
    EXPECT_LE(std::abs(grid[i] - raw[i]), 0x1p-33);
    EXPECT_EQ(grid[i], std::round(grid[i] * 0x1p32) * 0x1p-32);
  }
  auto sum = [](std::vector<double> v) { return std::accumulate(v.begin(), v.end(), 0.0); };
  auto split_sum = [](const std::vector<double>& v, std::size_t cut) {
    const double lo = std::accumulate(v.begin(), v.begin() + std::ptrdiff_t(cut), 0.0);
    const double hi = std::accumulate(v.begin() + std::ptrdiff_t(cut), v.end(), 0.0);
    return hi + lo;
  };
  const double forward = sum(grid);
  int raw_differs = 0;
  for (int k = 0; k < 20; ++k) {
    auto g = grid, r = raw;
    std::vector<std::size_t> order(g.size());
    std::iota(order.begin(), order.end(), 0);
    std::shuffle(order.begin(), order.end(), rng);
    for (std::size_t i = 0; i < order.size(); ++i) g[i] = grid[order[i]], r[i] = raw[order[i]];
    EXPECT_EQ(sum(g), forward) << "shuffle " << k;
    EXPECT_EQ(split_sum(g, std::size_t(k) * 997 % g.size()), forward) << "shuffle " << k;
    raw_differs += sum(r) != sum(raw);
  }
  EXPECT_GT(raw_differs, 0);
  // NaN stays NaN (a diverged state must still trip the guards, not vanish into a sum).
  EXPECT_TRUE(std::isnan(on_grid(NAN)));
}

}  // namespace
}  // namespace segscale::dem
