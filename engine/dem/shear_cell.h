// The paper's shear cell (MISSION.md section 2) built from a DemScene and driven in two
// phases: preparation (random insertion, settling under gravity with a temporary drag) and the
// sheared, measured phase (lid at u0, drag off). It records raw outputs only: the intruder
// trajectory for intruder scenes, and at each sampling time the per-bin sums that profiles and
// concentrations are made from plus the contact forces across horizontal planes.
// Guards stop a run that blows up (NaN, runaway speed, deep overlap, a particle escaping).
#pragma once

#include <random>
#include <vector>

#include "engine/core/progress.h"
#include "engine/core/status.h"
#include "engine/dem/system.h"
#include "engine/scene/dem_scene.h"

namespace segscale::dem {

// Per-bin sums at one sampling time. Bin k covers [k w, (k+1) w); plane k sits at the bin
// centre (k + 1/2) w. Fields a scene does not need stay empty.
struct DemSample {
  double t_s = 0;                 // time since the start of shear
  double lid_z_m = 0;             // height of the lid particles' centres
  std::vector<double> count;      // free bulk particles with their centre in the bin
  std::vector<double> sum_vx;     // of those particles, m/s
  std::vector<double> volume_m3;  // solids volume in the bin (spherical caps), all free grains
  std::vector<double> volume_small_m3;         // mixtures only: small-species volume in the bin
  std::vector<double> plane_fx_n, plane_fz_n;  // contact force on the grains above plane k
};

struct TrajectoryPoint {
  double t_s, x_m, y_m, z_m;
};

struct DemOutputs {
  double bin_width_m = 0;
  int bins = 0;
  double area_m2 = 0;
  std::vector<TrajectoryPoint> intruder;  // intruder scenes only
  std::vector<DemSample> samples;
  double settle_s = 0;               // preparation time actually simulated
  double settle_mean_speed_mps = 0;  // at the end of preparation
  long long rebuilds = 0;
};

// Guard thresholds (why: far outside anything a stable dense flow produces, yet reached within
// a few steps by any real blow-up).
inline constexpr double kMaxOverlapFraction = 0.1;  // of the smaller diameter
inline constexpr double kMaxSpeedFactor = 20;       // times (u0 + sqrt(g h)) + 1 m/s

struct ShearCellState {
  SystemState system;
  DemOutputs outputs;
  int phase = 0;  // 0 preparing, 1 shearing, 2 done
  long long phase_step = 0;
};

// The Verlet skin a shear cell uses for a scene (dt resolved): about 40 steps of lid travel
// between rebuilds, within a fifth to a half of the smallest diameter.
double shear_cell_skin_m(const DemScene& resolved);

class ShearCell {
 public:
  // scene must be valid and runnable; its dt is resolved here when it says auto.
  ShearCell(const DemScene& scene, int threads);

  // Insertion and settling. Fails with kCancelled, or kFailed if a guard trips.
  Status prepare(const CancelToken* cancel, const ProgressSink& progress);
  // The sheared phase, from wherever it stands; stops early (still ok) after max_steps steps
  // when max_steps >= 0, so that a caller can snapshot mid-run.
  Status shear(const CancelToken* cancel, const ProgressSink& progress, long long max_steps = -1);

  bool finished() const { return state_phase_ == 2; }
  ShearCellState snapshot() const;
  void restore(const ShearCellState& s);

  const DemOutputs& outputs() const { return out_; }
  const System& system() const { return sys_; }
  const DemScene& scene() const { return scene_; }
  std::size_t particle_count() const { return sys_.particles().size(); }
  long long shear_steps() const { return shear_steps_; }
  long long shear_steps_done() const { return state_phase_ == 2 ? shear_steps_ : phase_step_; }
  int intruder_index() const;

 private:
  static Particles build_particles(const DemScene& s, std::mt19937_64& rng, double& lid_z);
  Status guard(const char* phase) const;
  Status settle(long long min_steps, long long max_steps, const CancelToken* cancel,
                const ProgressSink& progress);
  void insert_intruder();
  void record_sample();
  void record_trajectory();

  DemScene scene_;
  System sys_;
  DemOutputs out_;
  int state_phase_ = 0;
  long long phase_step_ = 0;
  long long settle_steps_ = 0, shear_steps_ = 0, sample_every_ = 1, trajectory_every_ = 1;
  PlaneForces planes_;
  std::mt19937_64 rng_;
  int threads_ = 1;
};

}  // namespace segscale::dem
