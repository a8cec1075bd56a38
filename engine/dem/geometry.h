// Geometry shared by the DEM loop and the analysis: periodic minimum image, a displacement
// rounded for order-free sums, and the volume of a sphere inside a horizontal slab (spherical
// caps, MISSION.md section 3).
#pragma once

#include <algorithm>
#include <cmath>
#include <numbers>

namespace segscale::dem {

// Shortest periodic image of a separation d on a side of length box (requires |d| < 1.5 box).
inline double min_image(double d, double box) {
  if (d > 0.5 * box) return d - box;
  if (d < -0.5 * box) return d + box;
  return d;
}

// Wraps a coordinate into [0, box). Nearly every coordinate is inside already, and fmod of
// one is that coordinate: the test first skips a library call per coordinate (the same bits).
inline double wrap(double x, double box) {
  if (x >= 0 && x < box) return x;
  x = std::fmod(x, box);
  if (x < 0) x += box;
  return x >= box ? 0.0 : x;
}

// u rounded to a multiple of 2^-32 m (0.23 nm): sums of such values are exact while below 2^21
// m, so they do not depend on the order of the adds, and the layers' drifts (System's rebuild
// test) are the same for any split of the particles into ranges. (q + M) - M rounds q to an
// integer for |q| < 2^51 (the build does not reassociate floating-point adds); NaN stays NaN.
inline double on_grid(double u) {
  constexpr double kM = 0x1.8p52;
  return ((u * 0x1p32 + kM) - kM) * 0x1p-32;
}

// Volume of the sphere (centre height zc, radius r) between the planes z = a and z = b > a:
// the integral of pi (r^2 - u^2) du over the part of [a - zc, b - zc] inside [-r, r].
inline double sphere_slab_volume(double zc, double r, double a, double b) {
  auto prim = [r](double u) {
    u = std::clamp(u, -r, r);
    return std::numbers::pi * (r * r * u - u * u * u / 3.0);
  };
  return prim(b - zc) - prim(a - zc);
}

}  // namespace segscale::dem
