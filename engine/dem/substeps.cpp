// Multiple time stepping for a light intruder (System::find_fast to System::fast_pairs_close):
// the intruder and its contacts take several sub-steps per step against the other particles'
// straight-line motion within the step, and its partners get the sub-steps' mean force.
#include <algorithm>
#include <cmath>
#include <vector>

#include "engine/dem/geometry.h"
#include "engine/dem/pair_law.h"
#include "engine/dem/system.h"

namespace segscale::dem {
using namespace detail;  // the pair law (pair_law.h)

// Multiple time stepping (r-RESPA in spirit, for one light particle in a heavy bed). Within a
// step of dt every other particle drifts in a straight line (velocity Verlet), so it is known
// at any time tau of the step: x(tau) = x(t + dt) - (dt - tau) v. A sub-stepped particle takes
// n velocity-Verlet sub-steps of h = dt/n against those positions, its contacts' springs and
// history advancing by h. Its partners receive the sub-steps' forces averaged over the step as
// part of their force at t + dt: the impulse they get equals the one it got, so momentum is
// kept (up to the half-step stagger of velocity Verlet), and they never see its fast
// oscillation, which only a small step resolves.
void System::find_fast() {
  const auto& p = st_.p;
  fast_.clear();
  fast_slot_.clear();
  if (substeps_ <= 1) return;
  fast_slot_.assign(p.size(), -1);
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.role[i] != Role::kIntruder || p.inv_mass[i] == 0) continue;
    fast_slot_[i] = std::int32_t(fast_.size());
    fast_.push_back(std::int32_t(i));
  }
  if (fast_.empty()) fast_slot_.clear();
  fast_reach_r_m_ = 0;  // the largest partner radius: how far their pairs reach
  for (double r : p.radius) fast_reach_r_m_ = std::max(fast_reach_r_m_, r);
  // Their force at the latest sub-step is kept in the particle arrays between steps.
  fast_f_.resize(fast_.size());
  for (std::size_t a = 0; a < fast_.size(); ++a) {
    const auto i = std::size_t(fast_[a]);
    fast_f_[a] = {p.fx[i], p.fy[i], p.fz[i], p.tx[i], p.ty[i], p.tz[i]};
  }
  fast_dev_.assign(fast_.size(), 0.0);
}

void System::save_fast() {
  const auto& p = st_.p;
  const auto& nl = st_.list;
  auto& kin = fast_saved_.kin;
  auto& hist = fast_saved_.hist;
  kin.clear(), hist.clear();
  for (const auto i : fast_) {
    for (const auto* v : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.wx, &p.wy, &p.wz, &p.fx, &p.fy,
                          &p.fz, &p.tx, &p.ty, &p.tz})
      kin.push_back((*v)[std::size_t(i)]);
    for (auto k = nl.start[i]; k < nl.start[i + 1] && !nl.hx.empty(); ++k)
      hist.insert(hist.end(), {nl.hx[k], nl.hy[k], nl.hz[k]});
  }
}

void System::restore_fast() {
  auto& p = st_.p;
  auto& nl = st_.list;
  std::size_t q = 0, r = 0;
  for (const auto i : fast_) {
    for (auto* v : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.wx, &p.wy, &p.wz, &p.fx, &p.fy, &p.fz,
                    &p.tx, &p.ty, &p.tz})
      (*v)[std::size_t(i)] = fast_saved_.kin[q++];
    for (auto k = nl.start[i]; k < nl.start[i + 1] && !nl.hx.empty(); ++k) {
      nl.hx[k] = fast_saved_.hist[r++], nl.hy[k] = fast_saved_.hist[r++];
      nl.hz[k] = fast_saved_.hist[r++];
    }
  }
  for (std::size_t a = 0; a < fast_.size(); ++a) {
    const auto i = std::size_t(fast_[a]);
    fast_f_[a] = {p.fx[i], p.fy[i], p.fz[i], p.tx[i], p.ty[i], p.tz[i]};
  }
}

void System::advance_fast() {
  auto& p = st_.p;
  const int n = substeps_;
  const double h = dt_s_ / n, hh = 0.5 * h;
  fast_raw_.clear();
  fast_lid_fz_ = 0, fast_overlap_ = 0;
  std::fill(fast_dev_.begin(), fast_dev_.end(), 0.0);
  auto kick = [&] {
    for (std::size_t a = 0; a < fast_.size(); ++a) {
      const auto i = std::size_t(fast_[a]);
      const auto& f = fast_f_[a];
      const double im = p.inv_mass[i], ii = p.inv_inertia[i];
      p.vx[i] += hh * f[0] * im, p.vy[i] += hh * f[1] * im, p.vz[i] += hh * f[2] * im;
      p.wx[i] += hh * f[3] * ii, p.wy[i] += hh * f[4] * ii, p.wz[i] += hh * f[5] * ii;
    }
  };
  for (int s = 1; s <= n; ++s) {
    kick();
    for (std::size_t a = 0; a < fast_.size(); ++a) {
      const auto i = std::size_t(fast_[a]);
      p.x[i] += h * p.vx[i], p.y[i] += h * p.vy[i], p.z[i] += h * p.vz[i];
      // Where the forces are evaluated is where the list must hold.
      const double dx = min_image(p.x[i] - st_.ref_x[i], length_m_) - layer_pred_[layer_[i]];
      const double dy = min_image(p.y[i] - st_.ref_y[i], width_m_);
      const double dz = p.z[i] - st_.ref_z[i];
      fast_dev_[a] = std::max(fast_dev_[a], dx * dx + dy * dy + dz * dz);
    }
    if (law_.has_tangential())
      fast_forces<true>(s * h, h, 1.0 / n, s == n);
    else
      fast_forces<false>(s * h, h, 1.0 / n, s == n);
    kick();
  }
  // The partners' force at the end of the step. The step's average a_n is centred half a step
  // early: given as it is, the partners would answer the intruder half a step late, an error of
  // first order in dt (measured: 10 % in the restitution of a 2.5-step collision). Extrapolated,
  // 3/2 a_n - 1/2 a_(n-1) is the force at the step's end to second order, and over a whole
  // contact its sum is still the sum of the a_n: the partners' impulse is the intruder's.
  aggregate_fast();
  fast_spill_.clear();
  const auto& pj = st_.mts_partner;
  const auto& pf = st_.mts_force;
  std::size_t q = 0;
  auto take_prev = [&](std::int32_t j) {  // -1/2 a_(n-1) of partners up to j
    for (; q < pj.size() && pj[q] <= j; ++q) {
      if (pj[q] == j) break;
      Spill sp{pj[q], {}};
      for (int c = 0; c < 6; ++c) sp.f[c] = -0.5 * pf[6 * q + std::size_t(c)];
      fast_spill_.push_back(sp);
    }
  };
  for (const Spill& a : fast_avg_) {
    take_prev(a.j);
    Spill sp{a.j, {}};
    const bool both = q < pj.size() && pj[q] == a.j;
    for (int c = 0; c < 6; ++c)
      sp.f[c] = 1.5 * a.f[c] - (both ? 0.5 * pf[6 * q + std::size_t(c)] : 0.0);
    if (both) ++q;
    fast_spill_.push_back(sp);
  }
  take_prev(std::numeric_limits<std::int32_t>::max());
}

// fast_raw_ summed per partner, in partner order (a fixed order: the same bits every run).
void System::aggregate_fast() {
  std::stable_sort(fast_raw_.begin(), fast_raw_.end(),
                   [](const Spill& a, const Spill& b) { return a.j < b.j; });
  fast_avg_.clear();
  for (const Spill& r : fast_raw_) {
    if (fast_avg_.empty() || fast_avg_.back().j != r.j) {
      fast_avg_.push_back(r);
    } else {
      for (int c = 0; c < 6; ++c) fast_avg_.back().f[c] += r.f[c];
    }
  }
}

template <bool kTangential>
void System::fast_forces(double tau_s, double h_s, double weight, bool last) {
  auto& p = st_.p;
  auto& nl = st_.list;
  const auto& lid = st_.lid;
  const double back = dt_s_ - tau_s;  // how far the others are to be taken back along their path
  const double kn = law_.kn_npm, gn = law_.gamma_n;
  const bool pem = law_.per_effective_mass;
  const double plane_top = lid.ref_z_m - back * lid.vz_mps + lid.plane_offset_m;
  const double drag = st_.drag_tau_s > 0 ? 1.0 / st_.drag_tau_s : 0.0;
  PlaneForces* planes = last ? fast_planes_target_ : nullptr;
  const std::size_t np = planes ? planes->fz_n.size() : 0;
  if (planes) fast_planes_.assign(2 * np, 0.0);
  for (auto& f : fast_f_) f.fill(0.0);
  for (std::size_t a = 0; a < fast_.size(); ++a) {
    const auto i = std::size_t(fast_[a]);
    auto& fi = fast_f_[a];
    const double xi = p.x[i], yi = p.y[i], zi = p.z[i], ri = p.radius[i];
    const double m = p.mass[i], c_body = pem ? gn * m : gn;
    fi[2] -= m * gravity_;
    if (drag > 0)
      fi[0] -= m * drag * p.vx[i], fi[1] -= m * drag * p.vy[i], fi[2] -= m * drag * p.vz[i];
    if (bottom_plane_ && zi < ri) fi[2] += normal_force_n(ri - zi, p.vz[i], kn, c_body);
    if (lid.enabled && zi + ri > plane_top) {
      const double f = normal_force_n(zi + ri - plane_top, -(p.vz[i] - lid.vz_mps), kn, c_body);
      fi[2] -= f;
      fast_lid_fz_ += weight * f;
    }
    for (auto k = nl.start[i]; k < nl.start[i + 1]; ++k) {
      const std::size_t j = std::size_t(nl.partner[k]);
      const std::int32_t sj = fast_slot_[j];
      const double bj = sj >= 0 ? 0.0 : back;  // another sub-stepped particle is where it is
      const double dx = min_image(xi - (p.x[j] - bj * p.vx[j]), length_m_);
      const double dy = min_image(yi - (p.y[j] - bj * p.vy[j]), width_m_);
      const double zj = p.z[j] - bj * p.vz[j];
      const double dz = zi - zj;
      const double rj = p.radius[j], rsum = ri + rj;
      const double r2 = dx * dx + dy * dy + dz * dz;
      if (r2 >= rsum * rsum) {
        if constexpr (kTangential) nl.hx[k] = nl.hy[k] = nl.hz[k] = 0;
        continue;
      }
      const double r = std::sqrt(r2);
      fast_overlap_ = std::max(fast_overlap_, (rsum - r) / (2 * std::min(ri, rj)));
      double f[3], c[3], cn, ct, none = 0;
      const double m_eff = 1.0 / (p.inv_mass[i] + p.inv_mass[j]);
      if (pem)
        damping<true>(law_, m_eff, cn, ct);
      else
        damping<false>(law_, m_eff, cn, ct);
      const PairMotion m = pair_motion(motion_of(p, i), motion_of(p, j));
      if constexpr (kTangential) {
        contact_force<true>(dx, dy, dz, r, ri, rj, cn, ct, m, law_, h_s, nl.hx[k], nl.hy[k],
                            nl.hz[k], f, c);
      } else {
        contact_force<false>(dx, dy, dz, r, ri, rj, cn, ct, m, law_, h_s, none, none, none, f, c);
      }
      fi[0] += f[0], fi[1] += f[1], fi[2] += f[2];
      fi[3] += ri * c[0], fi[4] += ri * c[1], fi[5] += ri * c[2];
      if (sj >= 0) {
        auto& fj = fast_f_[std::size_t(sj)];
        fj[0] -= f[0], fj[1] -= f[1], fj[2] -= f[2];
        fj[3] += rj * c[0], fj[4] += rj * c[1], fj[5] += rj * c[2];
      } else {
        fast_raw_.push_back({std::int32_t(j),
                             {-weight * f[0], -weight * f[1], -weight * f[2], weight * rj * c[0],
                              weight * rj * c[1], weight * rj * c[2]}});
      }
      if (np)
        add_to_planes(*planes, fast_planes_.data(), fast_planes_.data() + np, zi, zj, f[0], f[2]);
    }
  }
}

// After compute_forces(): the sub-stepped particles' own forces (from their last sub-step) go
// back into the arrays, and their share of the lid force, plane sums and overlap is added.
void System::finish_fast(PlaneForces* planes) {
  if (fast_.empty()) return;
  auto& p = st_.p;
  for (std::size_t a = 0; a < fast_.size(); ++a) {
    const auto i = std::size_t(fast_[a]);
    const auto& f = fast_f_[a];
    p.fx[i] = f[0], p.fy[i] = f[1], p.fz[i] = f[2], p.tx[i] = f[3], p.ty[i] = f[4], p.tz[i] = f[5];
  }
  st_.lid.fz_n += fast_lid_fz_;
  stats_.max_overlap_frac = std::max(stats_.max_overlap_frac, fast_overlap_);
  st_.mts_partner.clear(), st_.mts_force.clear();
  for (const Spill& a : fast_avg_) {
    st_.mts_partner.push_back(a.j);
    st_.mts_force.insert(st_.mts_force.end(), a.f, a.f + 6);
  }
  if (planes && fast_planes_.size() == 2 * planes->fz_n.size()) {
    const std::size_t np = planes->fz_n.size();
    for (std::size_t k = 0; k < np; ++k)
      planes->fx_n[k] += fast_planes_[k], planes->fz_n[k] += fast_planes_[np + k];
  }
  fast_planes_.clear();
}

// Whether a sub-stepped particle's pairs may have closed the skin at one of its sub-steps: its
// own largest deviation, its partners' at the end of the step (md) plus the way they travelled
// during it (dt v_max), and the layers' difference in reference drift.
bool System::fast_pairs_close(const std::vector<double>& md) const {
  const int ng = int(layer_n_.size()) - 1;
  for (std::size_t a = 0; a < fast_.size(); ++a) {
    const auto i = std::size_t(fast_[a]);
    const int la = layer_[i];
    const double own = std::sqrt(fast_dev_[a]) + dt_s_ * fast_vmax_;
    const int reach =
        int(std::ceil((st_.p.radius[i] + fast_reach_r_m_ + st_.skin_m) / layer_dz_m_));
    auto closes = [&](int b) {
      return own + md[b] + std::abs(layer_pred_[la] - layer_pred_[b]) >= st_.skin_m;
    };
    for (int b = std::max(0, la - reach); b <= std::min(ng - 1, la + reach); ++b) {
      if (closes(b)) return true;
    }
    if (lid_lo_ <= la + reach && la - reach <= lid_hi_ && closes(ng)) return true;
  }
  return false;
}

// System::initialise() (system.cpp) evaluates the sub-stepped particles' forces too.
template void System::fast_forces<true>(double, double, double, bool);
template void System::fast_forces<false>(double, double, double, bool);

}  // namespace segscale::dem
