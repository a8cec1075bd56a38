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
inline Vec3 tangential_force_n(Vec3& xi, const Vec3& n, const Vec3& vt, double dt_s, double kt_npm,
                               double c_t, double mu, double fn) {
  const double len0_sq = dot(xi, xi);
  const double xn = dot(xi, n);
  xi = {xi.x - xn * n.x, xi.y - xn * n.y, xi.z - xn * n.z};
  if (len0_sq > 0) {
    const double len1_sq = dot(xi, xi);
    if (len1_sq > 0) {
      const double s = std::sqrt(len0_sq / len1_sq);
      xi = {xi.x * s, xi.y * s, xi.z * s};
    }
  }
  xi = {xi.x + vt.x * dt_s, xi.y + vt.y * dt_s, xi.z + vt.z * dt_s};
  Vec3 ft{-kt_npm * xi.x - c_t * vt.x, -kt_npm * xi.y - c_t * vt.y, -kt_npm * xi.z - c_t * vt.z};
  const double ft_sq = dot(ft, ft);
  const double cap = mu * fn;
  if (ft_sq > cap * cap) {
    const double s = ft_sq > 0 ? cap / std::sqrt(ft_sq) : 0.0;
    ft = {ft.x * s, ft.y * s, ft.z * s};
    // The spring stretch that, with the dashpot, gives exactly the capped force.
    xi = {-(ft.x + c_t * vt.x) / kt_npm, -(ft.y + c_t * vt.y) / kt_npm,
          -(ft.z + c_t * vt.z) / kt_npm};
  }
  return ft;
}

}  // namespace segscale::dem
