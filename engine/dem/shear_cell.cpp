#include "engine/dem/shear_cell.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <unordered_map>

#include "engine/dem/geometry.h"
#include "engine/scene/stability.h"

namespace segscale::dem {
namespace {

// Loose random packing fraction of the insertion region: random sequential addition jams near
// 0.38, so 0.3 inserts quickly without a retry storm; the bed then settles to about 0.6.
constexpr double kInsertPacking = 0.30;

ContactLaw law_of(const DemScene& s) {
  ContactLaw law;
  law.kn_npm = s.kn_npm, law.kt_npm = s.kt_npm;
  law.gamma_n = s.gamma_n, law.gamma_t = s.gamma_t;
  law.per_effective_mass = s.damping == Damping::kPerEffectiveMass;
  law.friction = s.friction;
  return law;
}

// Random sequential addition in a periodic box, with a hash grid of cell size d_max.
class Inserter {
 public:
  Inserter(double L, double W, double d_max) : L_(L), W_(W), cs_(d_max) {
    nx_ = std::max(1, int(L / cs_)), ny_ = std::max(1, int(W / cs_));
  }
  bool fits(double x, double y, double z, double r) const {
    const int cx = cell(x, L_, nx_), cy = cell(y, W_, ny_), cz = int(std::floor(z / cs_));
    for (int dz = -1; dz <= 1; ++dz) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          auto it = grid_.find(key((cx + dx + nx_) % nx_, (cy + dy + ny_) % ny_, cz + dz));
          if (it == grid_.end()) continue;
          for (int k : it->second) {
            const auto& q = placed_[k];
            const double ex = min_image(x - q[0], L_), ey = min_image(y - q[1], W_), ez = z - q[2];
            const double rs = r + q[3];
            if (ex * ex + ey * ey + ez * ez < rs * rs) return false;
          }
        }
      }
    }
    return true;
  }
  // Large particles span several cells: they are also registered in the cells they reach.
  void add(double x, double y, double z, double r) {
    placed_.push_back({x, y, z, r});
    const int reach = int(std::ceil(r / cs_));
    const int cx = cell(x, L_, nx_), cy = cell(y, W_, ny_), cz = int(std::floor(z / cs_));
    for (int dz = -reach + 1; dz <= reach - 1; ++dz) {
      for (int dy = -reach + 1; dy <= reach - 1; ++dy) {
        for (int dx = -reach + 1; dx <= reach - 1; ++dx) {
          auto& v =
              grid_[key(((cx + dx) % nx_ + nx_) % nx_, ((cy + dy) % ny_ + ny_) % ny_, cz + dz)];
          if (std::find(v.begin(), v.end(), int(placed_.size() - 1)) == v.end()) {
            v.push_back(int(placed_.size() - 1));
          }
        }
      }
    }
  }

 private:
  static int cell(double x, double box, int n) {
    return std::min(n - 1, int(wrap(x, box) / box * n));
  }
  long long key(int x, int y, int z) const {
    return (static_cast<long long>(z) * ny_ + y) * nx_ + x;
  }
  double L_, W_, cs_;
  int nx_, ny_;
  std::vector<std::array<double, 4>> placed_;
  std::unordered_map<long long, std::vector<int>> grid_;
};

}  // namespace

Particles ShearCell::build_particles(const DemScene& s, std::mt19937_64& rng, double& lid_z) {
  const double L = s.length_m, W = s.width_m;
  const double dw = s.bulk_diameter_m(), rw = dw / 2;
  const double p = s.polydispersity;
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  auto poly = [&](double d) { return d * (1 + p * (2 * u01(rng) - 1)); };

  // Free grains: diameters first, then placement in random order.
  struct Grain {
    double d;
    Role role;
    std::uint8_t species;
  };
  std::vector<Grain> grains;
  const double solids = s.fill_fraction * L * W * s.height_m;
  const double k3 = std::numbers::pi / 6 * mean_cube_factor(p);
  if (s.is_mixture()) {
    const auto ns =
        std::llround(solids * s.small_fraction / (k3 * std::pow(s.small_diameter_m, 3)));
    const auto nl =
        std::llround(solids * (1 - s.small_fraction) / (k3 * std::pow(s.large_diameter_m, 3)));
    for (long long i = 0; i < ns; ++i) grains.push_back({poly(s.small_diameter_m), Role::kBulk, 0});
    for (long long i = 0; i < nl; ++i) grains.push_back({poly(s.large_diameter_m), Role::kBulk, 1});
  } else {
    const auto nb = std::llround(solids / (k3 * std::pow(dw, 3)));
    const std::uint8_t bulk_species = s.intruder == Intruder::kSmall ? 1 : 0;
    for (long long i = 0; i < nb; ++i) grains.push_back({poly(dw), Role::kBulk, bulk_species});
  }
  double vol = 0;
  for (const auto& g : grains) vol += std::numbers::pi / 6 * g.d * g.d * g.d;

  const double z_lo = dw;  // above the bottom wall layer (centres at rw)
  double h_ins = vol / (kInsertPacking * L * W);
  Inserter ins(L, W, s.is_mixture() ? s.large_diameter_m * (1 + p) : dw * (1 + p));
  struct Placed {
    double x, y, z, r;
    std::uint8_t species;
  };
  std::vector<Placed> placed;

  Particles out;
  // Bottom and top wall layers: square lattices of the bulk's nominal diameter, each backed
  // by a flat plane so that no grain, however small, can pass (MISSION.md section 8).
  const int nx = std::max(1, int(L / dw)), ny = std::max(1, int(W / dw));
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i)
      out.add((i + 0.5) * L / nx, (j + 0.5) * W / ny, rw, rw, s.density_kgm3, Role::kBottomWall, 0);
  }

  // Random order of species gives a well-mixed start.
  std::shuffle(grains.begin(), grains.end(), rng);
  for (const auto& g : grains) {
    const double r = g.d / 2;
    int tries = 0;
    for (;;) {
      const double x = u01(rng) * L, y = u01(rng) * W, z = z_lo + r + u01(rng) * (h_ins - 2 * r);
      if (ins.fits(x, y, z, r)) {
        ins.add(x, y, z, r);
        placed.push_back({x, y, z, r, g.species});
        break;
      }
      if (++tries % 200 == 0) h_ins *= 1.02;  // crowded: grow the region a little
    }
  }
  // Sort free grains by height for memory locality in the neighbour loops.
  std::stable_sort(placed.begin(), placed.end(),
                   [](const Placed& a, const Placed& b) { return a.z < b.z; });
  double ztop = 0;
  for (const auto& q : placed) {
    out.add(q.x, q.y, q.z, q.r, s.density_kgm3, Role::kBulk, q.species);
    ztop = std::max(ztop, q.z + q.r);
  }
  lid_z = std::max(ztop, z_lo + h_ins) + rw + 0.1 * dw;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i)
      out.add((i + 0.5) * L / nx, (j + 0.5) * W / ny, lid_z, rw, s.density_kgm3, Role::kTopWall, 0);
  }
  return out;
}

// Long enough that the list outlives about 40 steps of lid travel (few rebuilds at a large
// quick dt), short enough that the list stays short at the paper's dt. The lower bound was a
// tenth of a diameter until the pair loop got faster than the rebuilds: at the paper's dt
// (where 40 steps of lid travel is below both bounds) a fifth ran 4 % faster on one thread and
// 8 to 27 % on two, paper L2, 3 paired runs (tests/bench/dem_bench --skin). As the pair loop
// got faster still, the rebuilds' share grew: three eighths (0.45 mm there) ran 4.5 % faster
// than a fifth on one thread (10 of 10 paired rounds) and 6.6 % on two (9 of 10); 0.35 and 0.4
// of a diameter within 2 % of it, slower in most rounds. The upper bound, which the quick
// scale's dt reaches, was half a diameter until the search got faster (eight candidates at a
// time): 0.6 of one then ran 1.041x on one thread (8 of 8 paired rounds) and 1.024x on two (6
// of 8), quick L2; quick M2 1.047x and quick S1 1.02x (2 runs each, one thread), a 0.7 and 0.8
// mm skin in quick L2 1 % and 2 to 3 % slower. A longer skin only lists more pairs: the rebuild
// test keeps every list complete whatever its length.
double shear_cell_skin_m(const DemScene& resolved) {
  const double d_min = resolved.smallest_diameter_m();
  return std::clamp(40 * resolved.u0_mps * resolved.dt_s, 0.375 * d_min, 0.6 * d_min);
}

ShearCell::ShearCell(const DemScene& scene, int threads)
    : scene_(with_resolved_dt(scene)),
      sys_(Particles{}, scene.length_m, scene.width_m, law_of(scene), with_resolved_dt(scene).dt_s,
           scene.gravity_mps2, true) {
  rng_.seed(scene_.seed);
  double lid_z = 0;
  Particles particles = build_particles(scene_, rng_, lid_z);
  sys_ = System(std::move(particles), scene_.length_m, scene_.width_m, law_of(scene_), scene_.dt_s,
                scene_.gravity_mps2, true);
  threads_ = threads;
  sys_.set_threads(threads);
  sys_.set_reorder(true);
  sys_.set_intruder_substeps(scene_.intruder_substeps);  // a restored run needs it too
  sys_.set_skin(shear_cell_skin_m(scene_));
  const auto& p = sys_.particles();
  Lid lid;
  lid.enabled = true;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.role[i] == Role::kTopWall) lid.mass_kg += p.mass[i];
  }
  lid.load_n = scene_.p0_pa * scene_.length_m * scene_.width_m;
  lid.plane_offset_m = scene_.bulk_diameter_m() / 2;
  lid.ref_z_m = lid_z;
  // Preparation only: the lid, about 1000 times lighter than its load, would otherwise slam
  // into the loose bed; its drag caps its fall at 1.5 m/s.
  lid.drag_tau_s = 1.5 / (lid.load_n / lid.mass_kg + scene_.gravity_mps2);
  sys_.set_lid(lid);
  sys_.set_drag(scene_.settle_s > 0 ? scene_.settle_s / 10 : 0);

  settle_steps_ = std::llround(scene_.settle_s / scene_.dt_s);
  shear_steps_ = std::max(1LL, std::llround(scene_.duration_s / scene_.dt_s));
  sample_every_ = std::max(1LL, std::llround(scene_.sample_every_s / scene_.dt_s));
  trajectory_every_ = std::max(1LL, std::llround(scene_.trajectory_every_s / scene_.dt_s));
  out_.bin_width_m = scene_.bin_width_m;
  out_.area_m2 = scene_.length_m * scene_.width_m;
  sys_.initialise();
}

int ShearCell::intruder_index() const {
  const auto& p = sys_.particles();
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.role[i] == Role::kIntruder) return int(i);
  }
  return -1;
}

Status ShearCell::guard(const char* phase) const {
  const auto& p = sys_.particles();
  const auto& lid = sys_.lid();
  const double vmax =
      kMaxSpeedFactor * (scene_.u0_mps + std::sqrt(scene_.gravity_mps2 * scene_.height_m)) + 1.0;
  const double ztop = lid.ref_z_m + lid.plane_offset_m;
  const double t = (state_phase_ == 0 ? phase_step_ : phase_step_) * scene_.dt_s;
  auto fail = [&](const std::string& why) {
    char where[96];
    std::snprintf(where, sizeof where, " (%s phase, t = %.6g s, step %lld)", phase, t, phase_step_);
    return Status(Code::kFailed, "numerical blow-up: " + why + where +
                                     "; the scene passed the stability check, so a smaller dt_s "
                                     "or gentler parameters are needed");
  };
  if (sys_.diverged()) return fail("particle positions diverged (non-finite or flung far away)");
  if (!std::isfinite(lid.ref_z_m) || !std::isfinite(lid.vz_mps))
    return fail("the lid's position is not finite");
  if (sys_.last_force_stats().max_overlap_frac > kMaxOverlapFraction) {
    char b[128];
    std::snprintf(b, sizeof b, "an overlap reached %.3g of the smaller diameter (limit %.2g)",
                  sys_.last_force_stats().max_overlap_frac, kMaxOverlapFraction);
    return fail(b);
  }
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (is_wall(p.role[i])) continue;
    const double v2 = p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i] + p.vz[i] * p.vz[i];
    if (!std::isfinite(v2) || !std::isfinite(p.z[i]) || !std::isfinite(p.x[i]) ||
        !std::isfinite(p.y[i])) {
      return fail("particle " + std::to_string(i) + " has a non-finite position or velocity");
    }
    if (v2 > vmax * vmax) {
      char b[160];
      std::snprintf(b, sizeof b,
                    "particle %zu moves at %.3g m/s, beyond the runaway limit %.3g m/s", i,
                    std::sqrt(v2), vmax);
      return fail(b);
    }
    if (p.z[i] < -p.radius[i] || p.z[i] > ztop + p.radius[i]) {
      char b[160];
      std::snprintf(b, sizeof b, "particle %zu left the cell (z = %.4g m, walls at 0 and %.4g m)",
                    i, p.z[i], ztop);
      return fail(b);
    }
  }
  return Status::ok();
}

Status ShearCell::settle(long long min_steps, long long max_steps, const CancelToken* cancel,
                         const ProgressSink& progress) {
  const long long total = settle_steps_ + shear_steps_;
  // Settle for min_steps, then keep settling (up to max_steps) while grains still move faster
  // than 2 % of sqrt(g d): the nearly elastic contacts would otherwise keep the bed ringing.
  const double v_rest = 0.02 * std::sqrt(scene_.gravity_mps2 * scene_.bulk_diameter_m());
  long long k = 0;
  while (k < max_steps) {
    // Up to the next step with a check after it, in one System::steps (see shear()).
    const long long m = std::min({max_steps - k, 100 - phase_step_ % 100, 1000 - k % 1000});
    sys_.steps(m);
    k += m;
    phase_step_ += m;
    if (phase_step_ % 100 == 0) {
      if (auto st = guard("settling"); !st.is_ok()) return st;
    }
    // Cancellation is polled every 200 steps (a fraction of a second even on big cells).
    if (phase_step_ % 200 == 0 && cancel && cancel->load()) {
      return Status(Code::kCancelled, "cancelled during settling");
    }
    if (phase_step_ % 2000 == 0) {
      if (progress) {
        // Settling may run past settle_s (up to 4x, until the bed is at rest); the job's
        // fraction then waits at the settling share, so it never steps back when shear starts.
        progress({"settle", double(std::min(phase_step_, settle_steps_)) / double(total),
                  std::min(1.0, double(phase_step_) / double(std::max(1LL, settle_steps_))),
                  phase_step_});
      }
    }
    if (k >= min_steps && k % 1000 == 0) {
      const auto& p = sys_.particles();
      double s2 = 0;
      int n = 0;
      for (std::size_t i = 0; i < p.size(); ++i) {
        if (is_wall(p.role[i])) continue;
        s2 += p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i] + p.vz[i] * p.vz[i];
        ++n;
      }
      out_.settle_mean_speed_mps = std::sqrt(s2 / std::max(1, n));
      if (out_.settle_mean_speed_mps < v_rest) break;
    }
  }
  return Status::ok();
}

void ShearCell::insert_intruder() {
  // The intruder joins the settled bed: at the preset's z* (of the bed height), it takes the
  // place of the nearest bulk grain and of any other grain it would overlap. Inserting it
  // before settling would let a small intruder percolate through the loose packing.
  const auto& p = sys_.particles();
  const double L = scene_.length_m, W = scene_.width_m;
  const double ri = scene_.intruder_diameter_m() / 2;
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double tx = u01(rng_) * L, ty = u01(rng_) * W;
  const double tz = scene_.intruder_start_z_frac * sys_.lid().ref_z_m;
  std::size_t best = 0;
  double best_d2 = INFINITY;
  auto dist2 = [&](std::size_t i, double x, double y, double z) {
    const double dx = min_image(p.x[i] - x, L), dy = min_image(p.y[i] - y, W), dz = p.z[i] - z;
    return dx * dx + dy * dy + dz * dz;
  };
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.role[i] != Role::kBulk) continue;
    const double d2 = dist2(i, tx, ty, tz);
    if (d2 < best_d2) best_d2 = d2, best = i;
  }
  const double cx = p.x[best], cy = p.y[best], cz = p.z[best];
  Particles kept;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.role[i] == Role::kBulk) {
      const double reach = ri + p.radius[i];
      if (i == best || dist2(i, cx, cy, cz) < reach * reach) continue;
    }
    kept.add(p.x[i], p.y[i], p.z[i], p.radius[i], scene_.density_kgm3, p.role[i], p.species[i]);
    kept.vx.back() = p.vx[i], kept.vy.back() = p.vy[i], kept.vz.back() = p.vz[i];
  }
  kept.add(cx, cy, cz, ri, scene_.density_kgm3, Role::kIntruder,
           scene_.intruder == Intruder::kSmall ? 0 : 1);
  const Lid lid = sys_.lid();
  const double skin = sys_.snapshot().skin_m;
  sys_ = System(std::move(kept), L, W, law_of(scene_), scene_.dt_s, scene_.gravity_mps2, true);
  sys_.set_threads(threads_);
  sys_.set_reorder(true);
  sys_.set_skin(skin);
  sys_.set_intruder_substeps(scene_.intruder_substeps);
  sys_.set_lid(lid);
  sys_.set_drag(scene_.settle_s > 0 ? scene_.settle_s / 10 : 0);
  sys_.initialise();
}

Status ShearCell::prepare(const CancelToken* cancel, const ProgressSink& progress) {
  if (state_phase_ != 0) return Status::ok();
  if (cancel && cancel->load()) return Status(Code::kCancelled, "cancelled before settling");
  const bool intruder = scene_.intruder != Intruder::kNone;
  // Without an intruder all of settle_s goes to the bed; with one, 80 % before and 20 % after
  // it is inserted. Either may run up to 4x longer until the bed is at rest.
  const long long first = intruder ? (settle_steps_ * 4) / 5 : settle_steps_;
  if (auto st = settle(first, 4 * first, cancel, progress); !st.is_ok()) return st;
  if (intruder) {
    insert_intruder();
    const long long second = settle_steps_ - first;
    if (auto st = settle(second, 4 * second, cancel, progress); !st.is_ok()) return st;
  }
  out_.settle_s = phase_step_ * scene_.dt_s;
  // Start of shear: drag off, lid at u0. Bins cover the column up to the lid.
  sys_.set_drag(0);
  sys_.lid().drag_tau_s = 0;
  sys_.lid().vx_mps = scene_.u0_mps;
  sys_.lid().vz_mps = 0;
  out_.bins =
      int(std::ceil((sys_.lid().ref_z_m + scene_.bulk_diameter_m() / 2) / out_.bin_width_m));
  planes_.z0_m = 0.5 * out_.bin_width_m;
  planes_.dz_m = out_.bin_width_m;
  planes_.fx_n.assign(out_.bins, 0);
  planes_.fz_n.assign(out_.bins, 0);
  state_phase_ = 1;
  phase_step_ = 0;
  if (intruder) record_trajectory();
  return Status::ok();
}

void ShearCell::record_trajectory() {
  const int k = intruder_index();
  const auto& p = sys_.particles();
  out_.intruder.push_back({phase_step_ * scene_.dt_s, p.x[k], p.y[k], p.z[k]});
}

void ShearCell::record_sample() {
  const auto& p = sys_.particles();
  const int nb = out_.bins;
  const double w = out_.bin_width_m;
  DemSample s;
  s.t_s = phase_step_ * scene_.dt_s;
  s.lid_z_m = sys_.lid().ref_z_m;
  s.count.assign(nb, 0);
  s.sum_vx.assign(nb, 0);
  s.volume_m3.assign(nb, 0);
  const bool mixture = scene_.is_mixture();
  if (mixture) s.volume_small_m3.assign(nb, 0);
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (is_wall(p.role[i])) continue;
    const double z = p.z[i], r = p.radius[i];
    if (p.role[i] == Role::kBulk) {
      const int k = int(std::floor(z / w));
      if (k >= 0 && k < nb) s.count[k] += 1, s.sum_vx[k] += p.vx[i];
    }
    const int k0 = std::max(0, int(std::floor((z - r) / w)));
    const int k1 = std::min(nb - 1, int(std::floor((z + r) / w)));
    for (int k = k0; k <= k1; ++k) {
      const double v = sphere_slab_volume(z, r, k * w, (k + 1) * w);
      s.volume_m3[k] += v;
      if (mixture && p.species[i] == 0) s.volume_small_m3[k] += v;
    }
  }
  s.plane_fx_n = planes_.fx_n;
  s.plane_fz_n = planes_.fz_n;
  out_.samples.push_back(std::move(s));
}

Status ShearCell::shear(const CancelToken* cancel, const ProgressSink& progress,
                        long long max_steps) {
  if (state_phase_ == 0) return Status(Code::kInternal, "shear() before prepare()");
  if (state_phase_ == 2) return Status::ok();
  const long long total = settle_steps_ + shear_steps_;
  const bool track = scene_.intruder != Intruder::kNone;
  long long done = 0;
  while (phase_step_ < shear_steps_) {
    if (max_steps >= 0 && done >= max_steps) return Status::ok();
    // The steps up to the next one with something to do after it (a sample, the intruder's
    // trajectory, the checks every 100 steps, the end of the run or of this call) run as one
    // System::steps, whose passes are fused from one step to the next.
    long long m = std::min(shear_steps_ - phase_step_, 100 - phase_step_ % 100);
    if (max_steps >= 0) m = std::min(m, max_steps - done);
    m = std::min(m, sample_every_ - phase_step_ % sample_every_);
    if (track) m = std::min(m, trajectory_every_ - phase_step_ % trajectory_every_);
    const bool sample = (phase_step_ + m) % sample_every_ == 0;
    sys_.steps(m, sample ? &planes_ : nullptr);
    phase_step_ += m;
    done += m;
    if (sample) record_sample();
    if (track && phase_step_ % trajectory_every_ == 0) record_trajectory();
    if (phase_step_ % 100 == 0 || sample) {
      if (auto st = guard("shear"); !st.is_ok()) return st;
    }
    if (phase_step_ % 200 == 0 && cancel && cancel->load()) {
      return Status(Code::kCancelled, "cancelled during shear");
    }
    if (phase_step_ % 2000 == 0) {
      if (progress)
        progress({"shear", double(settle_steps_ + phase_step_) / double(total),
                  double(phase_step_) / double(shear_steps_), phase_step_});
    }
  }
  out_.rebuilds = sys_.rebuilds();
  state_phase_ = 2;
  return Status::ok();
}

ShearCellState ShearCell::snapshot() const {
  return {sys_.snapshot(), out_, state_phase_, phase_step_};
}

void ShearCell::restore(const ShearCellState& s) {
  sys_.restore(s.system);
  out_ = s.outputs;
  state_phase_ = s.phase;
  phase_step_ = s.phase_step;
  if (state_phase_ >= 1) {
    planes_.z0_m = 0.5 * out_.bin_width_m;
    planes_.dz_m = out_.bin_width_m;
    planes_.fx_n.assign(out_.bins, 0);
    planes_.fz_n.assign(out_.bins, 0);
  }
}

}  // namespace segscale::dem
