// Tangential force of a linear spring-dashpot contact with history (paper Eq. 3b), capped by
// Coulomb friction |F_t| <= mu F_n (Cundall & Strack). The elastic tangential displacement
// xi is kept per contact: each step it is rotated into the current tangent plane (keeping its
// length, so a rolling pair does not lose stored elastic energy), incremented by v_t dt, and,
// when sliding, reset to the value consistent with the capped force.
#pragma once

#include <cmath>

namespace segscale::dem {

struct Vec3 {
  double x, y, z;
};

inline double dot(const Vec3& a, const Vec3& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}

// Updates xi (m) in place and returns the tangential force on particle i, N.
//   n: unit normal from j to i; vt: tangential relative velocity of i's contact point (m/s);
//   fn: normal force magnitude (N); c_t: tangential dashpot (kg/s, m_eff included if needed).
//   inv_kt: 1 / kt_npm, by which the sliding stretch is multiplied: its three divisions were
//   16 % of the pair loop's contact law (bound by the divider; TSC timers, paper L2).
// Written without branches (each case computed on safe operands, then selected; a factor of
// exactly 1 where a case does not apply, which leaves the value bit for bit) so that the pair
// loop's batches vectorise (GCC will not vectorise a loop with a branch left in it).
inline Vec3 tangential_force_n(Vec3& xi, const Vec3& n, const Vec3& vt, double dt_s, double kt_npm,
                               double inv_kt, double c_t, double mu, double fn) {
  const double len0_sq = dot(xi, xi);
  const double xn = dot(xi, n);
  xi = {xi.x - xn * n.x, xi.y - xn * n.y, xi.z - xn * n.z};
  const double len1_sq = dot(xi, xi);
  const bool rescale = (len0_sq > 0) & (len1_sq > 0);
  const double keep_len = std::sqrt(len0_sq / (rescale ? len1_sq : 1.0));
  const double keep = rescale ? keep_len : 1.0;
  xi = {xi.x * keep + vt.x * dt_s, xi.y * keep + vt.y * dt_s, xi.z * keep + vt.z * dt_s};
  Vec3 ft{-kt_npm * xi.x - c_t * vt.x, -kt_npm * xi.y - c_t * vt.y, -kt_npm * xi.z - c_t * vt.z};
  const double ft_sq = dot(ft, ft);
  const double cap = mu * fn;
  const bool slide = ft_sq > cap * cap;  // implies ft_sq > 0
  const double cap_scale = cap / std::sqrt(slide ? ft_sq : 1.0);
  const double s = slide ? cap_scale : 1.0;
  ft = {ft.x * s, ft.y * s, ft.z * s};
  // Sliding: the spring stretch that, with the dashpot, gives exactly the capped force.
  const Vec3 xi_slip{-(ft.x + c_t * vt.x) * inv_kt, -(ft.y + c_t * vt.y) * inv_kt,
                     -(ft.z + c_t * vt.z) * inv_kt};
  xi = {slide ? xi_slip.x : xi.x, slide ? xi_slip.y : xi.y, slide ? xi_slip.z : xi.z};
  return ft;
}

}  // namespace segscale::dem
