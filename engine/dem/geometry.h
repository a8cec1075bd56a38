// Geometry shared by the DEM loop and the analysis: periodic minimum image and the volume of a
// sphere inside a horizontal slab (spherical caps, MISSION.md section 3).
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
