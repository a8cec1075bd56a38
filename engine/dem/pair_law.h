// The contact law for one pair, shared by the pair loop's batches (system.cpp) and the
// sub-stepped intruder (substeps.cpp), so that both evaluate the same expressions: the
// particles' motion as the law reads it, the dashpots, the force and torque of a contact, and
// a contact's share of the stress profile's planes. Internal to the DEM engine's sources.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>

#include "engine/dem/contact/normal.h"
#include "engine/dem/contact/tangential.h"
#include "engine/dem/system.h"

namespace segscale::dem::detail {

// A particle's motion as the contact law reads it (velocity, angular velocity, radius, inverse
// mass), from the particle arrays or from its packed record (System::motion_), and the
// relative motion of a pair: v_i - v_j, and ri w_i + rj w_j (whose cross product with the
// normal is the contact points' rotational velocity).
struct Motion {
  double vx, vy, vz, wx, wy, wz, r, im;
};
inline Motion motion_of(const Particles& p, std::size_t i) {
  return {p.vx[i], p.vy[i], p.vz[i], p.wx[i], p.wy[i], p.wz[i], p.radius[i], p.inv_mass[i]};
}
inline Motion motion_of(const double* m) {
  return {m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7]};
}
struct PairMotion {
  double dvx, dvy, dvz, ox, oy, oz;
};
inline PairMotion pair_motion(const Motion& i, const Motion& j) {
  return {i.vx - j.vx,
          i.vy - j.vy,
          i.vz - j.vz,
          i.r * i.wx + j.r * j.wx,
          i.r * i.wy + j.r * j.wy,
          i.r * i.wz + j.r * j.wz};
}

// The normal and tangential dashpots of a pair of effective mass m_eff, kg/s.
template <bool kPerEffectiveMass>
inline void damping(const ContactLaw& law, double m_eff, double& cn, double& ct) {
  cn = kPerEffectiveMass ? law.gamma_n * m_eff : law.gamma_n;
  ct = kPerEffectiveMass ? law.gamma_t * m_eff : law.gamma_t;
}

// One contact of the linear spring-dashpot law with Coulomb-capped tangential history (paper
// Eq. 3), shared by the pair loop's batches and the sub-stepped intruder. (dx, dy, dz) =
// x_i - x_j at distance r < ri + rj; (hx, hy, hz) is the pair's tangential history (updated).
// cn, ct: the dashpots in kg/s (times m_eff under per-effective-mass damping: damping() below).
// Returns the force on i in f and -(n x F_t) in c (each sphere's torque is its radius times c).
// Branch-free and always inlined, so that the batch loop around it vectorises.
template <bool kTangential>
[[gnu::always_inline]] inline void contact_force(double dx, double dy, double dz, double r,
                                                 double ri, double rj, double cn, double ct,
                                                 const PairMotion& m, const ContactLaw& law,
                                                 double dt, double& hx, double& hy, double& hz,
                                                 double f[3], double c[3]) {
  const double overlap = ri + rj - r;
  const double inv_r = 1.0 / r;
  const Vec3 nrm{dx * inv_r, dy * inv_r, dz * inv_r};
  // Relative velocity of i's contact point against j's: v_i - v_j - (ri w_i + rj w_j) x n.
  const double vrx = m.dvx - (m.oy * nrm.z - m.oz * nrm.y);
  const double vry = m.dvy - (m.oz * nrm.x - m.ox * nrm.z);
  const double vrz = m.dvz - (m.ox * nrm.y - m.oy * nrm.x);
  const double vn = vrx * nrm.x + vry * nrm.y + vrz * nrm.z;
  const double fn = normal_force_n(overlap, vn, law.kn_npm, cn);
  f[0] = fn * nrm.x, f[1] = fn * nrm.y, f[2] = fn * nrm.z;
  c[0] = c[1] = c[2] = 0;
  if constexpr (kTangential) {
    const Vec3 vt{vrx - vn * nrm.x, vry - vn * nrm.y, vrz - vn * nrm.z};
    Vec3 xi_t{hx, hy, hz};
    const Vec3 ft =
        tangential_force_n(xi_t, nrm, vt, dt, law.kt_npm, 1.0 / law.kt_npm, ct, law.friction, fn);
    hx = xi_t.x, hy = xi_t.y, hz = xi_t.z;
    f[0] += ft.x, f[1] += ft.y, f[2] += ft.z;
    // Torque r x F with the contact point at -ri n from i and +rj n from j (force -F_t): both
    // spheres get -r (n x F_t).
    c[0] = -(nrm.y * ft.z - nrm.z * ft.y);
    c[1] = -(nrm.z * ft.x - nrm.x * ft.z);
    c[2] = -(nrm.x * ft.y - nrm.y * ft.x);
  }
}

// Adds a contact's force on the upper particle to every plane strictly between the centres.
inline void add_to_planes(const PlaneForces& planes, double* pfx, double* pfz, double zi, double zj,
                          double fxi, double fzi) {
  const long np = long(planes.fz_n.size());
  const double zlo = std::min(zi, zj), zhi = std::max(zi, zj);
  const double sgn = zi > zj ? 1.0 : -1.0;  // force on the upper particle
  const long k0 = std::max(0L, long(std::ceil((zlo - planes.z0_m) / planes.dz_m)));
  const long k1 = std::min(np - 1, long(std::floor((zhi - planes.z0_m) / planes.dz_m)));
  for (long q = k0; q <= k1; ++q) {
    const double zq = planes.z0_m + q * planes.dz_m;
    if (zq <= zlo || zq >= zhi) continue;
    pfx[q] += sgn * fxi, pfz[q] += sgn * fzi;
  }
}

}  // namespace segscale::dem::detail
