// The DEM integrator: particles as structure-of-arrays, a Verlet neighbour list over a cell
// grid, the contact kernels, and velocity-Verlet steps for translation and rotation. It knows
// nothing of the shear-cell study: ShearCell builds one of these and drives it, and tests build
// tiny ones (two spheres in a big box) to check the physics against closed forms.
//
// Boundaries: periodic in x and y with the minimum image; optionally a frozen flat plane at
// z = 0 and a rigid lid (all particles of role kTopWall plus a flat plane just above them)
// that moves at a set x velocity and whose z motion follows its contact forces, weight and the
// applied load. Wall particles count as infinitely heavy in m_eff (as in the stability report).
//
// Thread safety: one System is driven by one thread; it uses OpenMP inside compute_forces().
// Determinism: for a given state and thread count a step gives identical bits (static loop
// partition, per-thread force buffers reduced in thread order).
#pragma once

#include <cstdint>
#include <vector>

#include "engine/dem/contact/tangential.h"

namespace segscale::dem {

enum class Role : std::uint8_t { kBulk = 0, kIntruder = 1, kBottomWall = 2, kTopWall = 3 };

inline bool is_wall(Role r) {
  return r == Role::kBottomWall || r == Role::kTopWall;
}

struct Particles {
  std::vector<double> x, y, z, vx, vy, vz, wx, wy, wz;
  std::vector<double> fx, fy, fz, tx, ty, tz;
  std::vector<double> radius, mass, inv_mass, inv_inertia;
  std::vector<Role> role;
  std::vector<std::uint8_t> species;  // 0 small, 1 large
  std::size_t size() const { return x.size(); }
  void add(double px, double py, double pz, double r, double density, Role role,
           std::uint8_t species);
};

struct ContactLaw {
  double kn_npm = 8.1e5, kt_npm = 8.6e5;
  double gamma_n = 12, gamma_t = 12;
  bool per_effective_mass = true;
  double friction = 0.5;
  bool has_tangential() const { return friction > 0 && kt_npm > 0; }
};

struct Lid {
  bool enabled = false;
  double mass_kg = 0;
  double load_n = 0;          // p0 * A, pushing down
  double vx_mps = 0;          // imposed streamwise speed
  double vz_mps = 0;          // free, from the force balance
  double fz_n = 0;            // net contact force on the lid at the current positions
  double plane_offset_m = 0;  // backing plane height above the lid particles' centres
  double drag_tau_s = 0;      // > 0 only during preparation
  double ref_z_m = 0;         // height of the lid particles' centres
};

// Half neighbour list in CSR form: partners of i are partner[start[i] .. start[i+1]). History
// xi of each entry is kept only when the law has a tangential spring.
struct NeighborList {
  std::vector<std::int32_t> start, partner;
  std::vector<double> hx, hy, hz;
};

// Everything needed to continue a run on the identical trajectory.
struct SystemState {
  Particles p;
  NeighborList list;
  std::vector<double> ref_x, ref_y, ref_z;
  Lid lid;
  double drag_tau_s = 0;
  long long step = 0;
  long long rebuilds = 0;
  double skin_m = 0;
  double r_cell_m = 0;  // radius the cell grid is sized for (fixed at initialise)
};

struct ForceStats {
  double max_overlap_frac = 0;  // largest overlap / smaller diameter this step
};

// Sums of contact forces across horizontal planes: for every contact whose particle centres
// lie on opposite sides of plane k, the force on the upper particle is added to (fx, fz)[k].
// Planes are uniform: z_k = z0_m + k dz_m for k < fz_n.size().
struct PlaneForces {
  double z0_m = 0, dz_m = 1;
  std::vector<double> fx_n, fz_n;
};

class System {
 public:
  System(Particles p, double length_m, double width_m, ContactLaw law, double dt_s,
         double gravity_mps2, bool bottom_plane);

  void set_lid(const Lid& lid) { st_.lid = lid; }
  Lid& lid() { return st_.lid; }
  const Lid& lid() const { return st_.lid; }
  // Viscous drag -m v / tau on free particles (preparation only); tau <= 0 turns it off.
  void set_drag(double tau_s) { st_.drag_tau_s = tau_s; }
  void set_threads(int n) { threads_ = n < 1 ? 1 : n; }
  // Verlet skin; the list is rebuilt before any pair can have closed it (see needs_rebuild). Set
  // before initialise().
  void set_skin(double skin_m) { st_.skin_m = skin_m; }
  // Reorder the particles by neighbour cell at every rebuild (a shear cell's choice: indices
  // then change over a run, so a caller holding particle indices must look them up again).
  void set_reorder(bool on) { reorder_ = on; }

  // Builds the list and evaluates forces at the current positions; call before step().
  void initialise();
  // One velocity-Verlet step. With planes != nullptr the plane sums of this step's forces are
  // recorded (only on sampling steps: it costs a loop over the planes each contact spans).
  void step(PlaneForces* planes = nullptr);

  const Particles& particles() const { return st_.p; }
  Particles& particles() { return st_.p; }
  const NeighborList& neighbors() const { return st_.list; }
  long long steps() const { return st_.step; }
  long long rebuilds() const { return st_.rebuilds; }
  double dt() const { return dt_s_; }
  const ForceStats& last_force_stats() const { return stats_; }
  double length() const { return length_m_; }
  double width() const { return width_m_; }

  // Translational + rotational kinetic energy of the free particles, J.
  double kinetic_energy() const;
  // True once a neighbour rebuild met non-finite or runaway positions.
  bool diverged() const { return diverged_; }
  // Elastic energy stored in the normal and tangential springs, J (for conservation tests).
  double spring_energy() const;

  SystemState snapshot() const { return st_; }
  void restore(const SystemState& s);

 private:
  void rebuild();
  bool needs_rebuild();
  void assign_layers();
  void permute(const std::vector<std::int32_t>& perm);
  template <bool kTangential>
  void compute_forces(PlaneForces* planes);

  SystemState st_;
  double length_m_, width_m_;
  ContactLaw law_;
  double dt_s_;
  double gravity_;
  bool bottom_plane_;
  int threads_ = 1;
  bool reorder_ = false;
  ForceStats stats_;
  bool diverged_ = false;
  // Per-thread scratch for the force reduction (never part of the state: recomputed each step).
  std::vector<std::vector<double>> scratch_;
  // Horizontal layers of the rebuild test, by each particle's position at the last rebuild
  // (derived from the state, so restore() recomputes them). big_ lists the particles larger
  // than the cells are sized for, with the number of layers their pairs may span.
  double layer_dz_m_ = 1;
  std::vector<std::int32_t> layer_;
  std::vector<std::pair<std::int32_t, int>> big_;
  int lid_lo_ = 0, lid_hi_ = -1;  // geometric layers the lid's particles sit in
  std::vector<double> layer_sum_, layer_u_;
  std::vector<int> layer_n_;
  std::vector<std::vector<double>> layer_dev_;  // per thread, per layer
};

}  // namespace segscale::dem
