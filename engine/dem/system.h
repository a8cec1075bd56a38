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
// Thread safety: one System is driven by one thread; it runs its own team of threads inside
// step().
//
// Sources: system.cpp (lists, ranges, forces, steps), substeps.cpp (multiple time stepping for
// a light intruder), and pair_law.h, the contact law for one pair that both evaluate.
// Determinism: for a given state a step gives identical bits on any number of threads, and
// whichever thread ran which range: every sum is added in the order one thread adds it (see
// bounds_), every other reduction is exact or a maximum.
#pragma once

#include <algorithm>
#include <array>
#include <atomic>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <vector>

#include "engine/core/line_aligned.h"
#include "engine/core/team.h"
#include "engine/dem/contact/tangential.h"

namespace segscale::dem {

enum class Role : std::uint8_t { kBulk = 0, kIntruder = 1, kBottomWall = 2, kTopWall = 3 };

inline bool is_wall(Role r) {
  return r == Role::kBottomWall || r == Role::kTopWall;
}

// Each column starts on a cache line (core::LineVector): the ranges of the step's threads begin
// at multiples of a line's particles (see bounds_), so no line of a column is written by two.
struct Particles {
  using Column = core::LineVector<double>;
  Column x, y, z, vx, vy, vz, wx, wy, wz;
  Column fx, fy, fz, tx, ty, tz;
  Column radius, mass, inv_mass, inv_inertia;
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
  core::LineVector<std::int32_t> start, partner;
  core::LineVector<double> hx, hy, hz;
};

// Everything needed to continue a run on the identical trajectory.
struct SystemState {
  Particles p;
  NeighborList list;
  Particles::Column ref_x, ref_y, ref_z;
  // Each rebuild-test layer's mean streamwise drift since the rebuild at the last step, and its
  // change over that step: the next step's test extrapolates from them (see needs_rebuild).
  std::vector<double> drift_u_m, drift_du_m;
  // Multiple time stepping: the force each partner of a sub-stepped particle got from it,
  // averaged over the last step (mts_force: fx fy fz tx ty tz per entry of mts_partner, sorted).
  std::vector<std::int32_t> mts_partner;
  std::vector<double> mts_force;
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

// How many list entries at a time the pair loop's distance test may take: 8 (AVX-512 CPUs,
// the default), 4 (AVX2) or 1; it takes the most the CPU allows up to lanes, and returns
// that. Every width gives the same bits: this is for the test that checks it, and for timing
// one against another. Not during a step.
int set_distance_test_lanes(int lanes);

// The larger of m and the largest squared speed v^2 = (vx^2 + vy^2) + vz^2 of particles [0, n)
// (the arrays start at the first) that are not sub-stepped (fslot < 0) and not in layer
// lid_layer; a NaN speed counts as 0. The drift's measure of the sub-stepped particles'
// partners' travel, vectorised: here for the test that compares it with one particle at a time.
double speed2_max(std::size_t n, const double* vx, const double* vy, const double* vz,
                  const std::int32_t* fslot, const std::int32_t* layer, std::int32_t lid_layer,
                  double m);

class System {
 public:
  System(Particles p, double length_m, double width_m, ContactLaw law, double dt_s,
         double gravity_mps2, bool bottom_plane);

  void set_lid(const Lid& lid) { st_.lid = lid; }
  Lid& lid() { return st_.lid; }
  const Lid& lid() const { return st_.lid; }
  // Viscous drag -m v / tau on free particles (preparation only); tau <= 0 turns it off.
  void set_drag(double tau_s) { st_.drag_tau_s = tau_s; }
  // n threads (a team of them: see core/team.h). in_turn runs the n threads' shares one after
  // another on the calling thread (the same bits, for checking that results do not depend on
  // which thread ran which range).
  void set_threads(int n, bool in_turn = false);
  // The threads' time in the step's loops and waiting between them (zero on one thread).
  core::Team::Stats thread_stats() const { return team_->stats(); }
  // Verlet skin; the list is rebuilt before any pair can have closed it (see needs_rebuild). Set
  // before initialise().
  void set_skin(double skin_m) { st_.skin_m = skin_m; }
  // Multiple time stepping: particles of role kIntruder, with all their contacts, take n
  // velocity-Verlet sub-steps of dt/n per step while the rest take one step of dt. For one light
  // intruder whose contacts alone would set dt (the S cases), the whole cell then runs at the
  // bulk's dt. Set before initialise(); 1 turns it off.
  void set_intruder_substeps(int n) { substeps_ = n < 1 ? 1 : n; }
  int intruder_substeps() const { return substeps_; }
  // Reorder the particles by neighbour cell at every rebuild (a shear cell's choice: indices
  // then change over a run, so a caller holding particle indices must look them up again).
  void set_reorder(bool on) { reorder_ = on; }

  // Builds the list and evaluates forces at the current positions; call before step().
  void initialise();
  // One velocity-Verlet step. With planes != nullptr the plane sums of this step's forces are
  // recorded (only on sampling steps: it costs a loop over the planes each contact spans).
  void step(PlaneForces* planes = nullptr) { steps(1, planes); }
  // n steps, the same bits as n calls of step(); planes (as in step()) for the last one only.
  // Between two steps of the call the closing half kick of one and the opening half kick and
  // drift of the next run in one job on the threads (one hand-off between them a step less:
  // see advance()).
  void steps(long long n, PlaneForces* planes = nullptr);

  // Read only: the step keeps copies of the positions (the pair loop's packed ones) that a
  // change from outside would leave stale; restore() is the way to set a state.
  const Particles& particles() const { return st_.p; }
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
  // One step; `drifted`: the previous step's force pass already gave this one its opening
  // kick and drift (see steps()); drift_next: give the next step its own. Returns drift_next.
  bool advance(PlaneForces* planes, bool drifted, bool drift_next);
  double lid_accel() const;  // from its force at the current positions
  void open_lid();           // the lid's opening half kick and move
  // The opening kick and drift of range t's free particles, [b, e), with the rebuild test's
  // measurements (range_out_); drift_lid(t) moves its lid particles with the lid and
  // measures them, which needs the lid's force summed over every range.
  void drift_range(int t, std::size_t b, std::size_t e, int buf);  // packs into copy buf
  // The same, with before(c, ce) run on each block of particles [c, ce) before its kick.
  template <class B>
  void drift_range(int t, std::size_t b, std::size_t e, int buf, B&& before);
  void drift_lid(int t);
  void rebuild();
  bool needs_rebuild();
  void assign_layers();
  // The smallest and largest value of v (a NaN is skipped: std::min and std::max keep their
  // first argument against it), over parts on the threads: the same for any split.
  std::pair<double, double> column_range(std::span<const double> v);
  // work_known: right after a rebuild, work_ holds each particle's work (the search's count)
  // and owner_ and touched_ fit the new list (the rebuild fills them on its threads).
  void balance_ranges(bool work_known = false);
  // The work of a particle for the balance: its own update, and per list entry (a contact
  // costs about six times a pair that does not touch).
  static constexpr double kWorkParticle = 2, kWorkEntry = 1, kWorkContact = 6;
  // runs_, lid_idx_, free_ and ghosts_ for the current list and ranges, and owner_, touched_,
  // row_lo_ and row_hi_ unless entries_known.
  void index_ranges(bool entries_known = false);
  // owner_ of the list entries of particles [b, e), whose last row ends at entry `end` (the
  // rebuild fills them while start[e] may not be final yet), and those rows' lowest and
  // highest partner (row_lo_, row_hi_; INT32_MAX and -1 for an empty row).
  void fill_owners(std::size_t b, std::size_t e, std::int32_t end) {
    const auto& nl = st_.list;
    for (std::size_t i = b; i < e; ++i) {
      const std::int32_t hi = i + 1 < e ? nl.start[i + 1] : end;
      std::int32_t lo_j = std::numeric_limits<std::int32_t>::max(), hi_j = -1;
      for (auto k = nl.start[i]; k < hi; ++k) {
        owner_[std::size_t(k)] = std::int32_t(i);
        lo_j = std::min(lo_j, nl.partner[std::size_t(k)]);
        hi_j = std::max(hi_j, nl.partner[std::size_t(k)]);
      }
      row_lo_[i] = lo_j, row_hi_[i] = hi_j;
    }
  }
  // Only a pair that touched at its last evaluation has a history (to clear when it parts).
  static bool has_history(const NeighborList& nl, std::size_t k) {
    return (nl.hx[k] != 0) | (nl.hy[k] != 0) | (nl.hz[k] != 0);
  }
  void permute(const std::vector<std::int32_t>& perm);
  // Forces at the current positions; kick_h != 0 also gives each free particle (not
  // sub-stepped) the half kick v += kick_h F / m, w += kick_h T / I with its final force.
  // drift_next: each range then also runs drift_range for the next step on its particles.
  template <bool kTangential>
  void compute_forces(PlaneForces* planes, double kick_h, bool drift_next = false);
  // xyzr_: each particle's x, y, z and radius side by side, so that the pair loop's distance
  // test loads a particle in one instruction from one line (it read four arrays: 7 % faster on
  // one thread, paper L2); motion_: its vx, vy, vz, wx, wy, wz, radius and inverse mass, one
  // line, which a range's pair loop reads for the other ranges' particles (see
  // compute_forces). Two copies of each on more than one thread (cur_ the current one), none
  // of motion_ on one. pack_positions() fills the current copies and sets packed_; pack(i) keeps
  // particle i current once moved, and the drift writes a motion record only where
  // another range reads it (export_idx_). One copy of xyzr_ on two threads, the exports' rows
  // kept in slots of their own and copied in at each force job's start, ran 0.994x (paper L2,
  // vCPUs on two dies, the same bits): the second copy costs nothing measurable (a racy single
  // copy's 1.03x came from the race's 9 to 11 % fewer contacts; README "Performance").
  void pack_positions();
  void pack_xyzr(std::size_t b, std::size_t e, int buf);  // particles [b, e)' rows
  // A motion record, read by another range's pair loop in the next job (its owner never reads
  // it): written past this core's caches (non-temporal stores, a whole line each), where a plain
  // store had to take each line back from the reading core first (two dies apart on some
  // hosts): two threads 1.018x, 1.010x, 1.009x and 1.008x (paper L2, 36 paired rounds in four
  // runs, 29 won; AMD EPYC VM with its vCPUs 164 to 206 ns apart), the same bits; with the
  // vCPUs 57 ns apart (sharing a cache, which the streamed lines now bypass) 0.992x (16 rounds,
  // 5 won). Kept for the far placement, where two threads fall short of 1.8x. end_streams()
  // orders them before whatever the thread writes next (the job's end, or the next job's
  // start, which publishes them). The exported rows of the packed positions (xyzr_, which the
  // owner's own pair loop reads too) streamed as well, and prefetched back at the owner's next
  // job: 1.008x (10 rounds, 6 won), not kept; their lines taken for writing early instead
  // (prefetchw at the job's start): 0.989x (8 rounds, 1 won).
  void pack_motion(std::size_t i, int buf);
  void end_streams();
  // Particles [b, e) into copy buf, every motion record on more than one thread: for a full
  // repack (pack_positions) and single particles moved outside the drift (the lid's, the
  // sub-stepped ones). The drift packs its blocks itself, records only for export_idx_.
  void pack(std::size_t b, std::size_t e, int buf) {
    pack_xyzr(b, e, buf);
    if (threads_ > 1) {
      for (std::size_t i = b; i < e; ++i) pack_motion(i, buf);
      end_streams();
    }
  }
  void pack(std::size_t i) { pack(i, i + 1, cur_); }
  void find_fast();
  void save_fast();
  void restore_fast();
  template <bool kTangential>
  void fast_forces(double tau_s, double h_s, double weight, bool last);
  void advance_fast();
  void aggregate_fast();
  void finish_fast(PlaneForces* planes);
  bool fast_pairs_close(const std::vector<double>& md) const;
  // Runs f(range, begin, end) over the balanced particle ranges (bounds_) on threads_ threads,
  // range t on member threads - 1 - t (a member takes another's only if that one has not
  // started it: see claims_).
  template <class F>
  void for_ranges(F&& f);
  // The same over nr ranges [begin(t), begin(t+1)), t < nr (for work whose result does not
  // depend on the split, such as the neighbour search).
  template <class B, class F>
  void run_ranges(int nr, B&& begin, F&& f);
  // The same over `parts` equal shares of [0, n).
  template <class F>
  void run_equal_parts(std::size_t n, int parts, F&& f);
  // Equal shares for the passes over particles whose result does not depend on the split
  // (their work is the same per particle): enough to balance two or three threads.
  static constexpr int kWorkParts = 16;
  // Particles per block in the step's vectorised passes (their columns stay in L1 between the
  // vector loop and the scalar one after it).
  static constexpr std::size_t kBlock = 256;

  SystemState st_;
  double length_m_, width_m_;
  ContactLaw law_;
  double dt_s_;
  double gravity_;
  bool bottom_plane_;
  int threads_ = 1;
  // Work stealing over the parts of a pass (run_ranges): thread m owns a contiguous block of
  // them, q = threads - 1 - m, and runs it from the front (even q) or the back (odd q), then
  // takes what is left of the others' from the end their owners reach last, which keeps each
  // thread on its own particles (and caches) otherwise. The step's ranges are one part per
  // block: their split follows the threads' speeds instead (balance_ranges). One word per
  // block: its next part (low half) and end (high half), each in a cache line of its own: in
  // one line, each thread's claim on its own block took the line from the other core.
  struct alignas(64) Claim {
    std::atomic<std::uint64_t> w{0};
  };
  std::unique_ptr<Claim[]> claims_;
  std::unique_ptr<core::Team> team_ = std::make_unique<core::Team>(1);  // threads_ members
  bool reorder_ = false;
  ForceStats stats_;
  bool diverged_ = false;
  // Range t (one per thread: threads_ of them) is particles [bounds_[t], bounds_[t+1]), split so
  // that the ranges take the same time (balance_ranges: the work model, corrected by each range's
  // measured time), recomputed at each rebuild, each bound a multiple of a cache line's doubles
  // (on_line in system.cpp: no line of a column holds two ranges' particles). A range writes its
  // own particles alone: it adds its own rows' pairs (a pair is listed in the row of its lower
  // index, bar big and sub-stepped particles' pairs) into both particles where both are its own,
  // and evaluates the pairs of other ranges' rows that reach its particles a second time, as
  // ghosts, for its own side. Every sum is kept in the order one thread adds it, so that results do
  // not depend on the split, and so not on the thread count (bit for bit): one thread runs the list
  // backwards, from its last entry to its first, so a particle's terms come in the order of
  // the entries that list it, descending; a range runs its ghosts from higher ranges' rows (a
  // big particle's), its own rows, then its ghosts from lower ranges' rows, each backwards.
  // Against four ranges a thread, whose pairs across a boundary were spilled for their owner to
  // add in a second job: two threads 5.3 % faster (paper L2, 16 paired rounds, 14 won), one
  // thread unchanged (1.001, 12 rounds); see the tenth round in
  // tests/bench/PERFORMANCE_HISTORY.md.
  std::vector<std::size_t> bounds_;
  // A force and torque for particle j: a sub-stepped particle's terms on a partner.
  struct Spill {
    std::int32_t j;
    double f[6];  // fx, fy, fz, tx, ty, tz
  };
  // A range's ghosts, by entry of the list (ascending; the first `below` in lower ranges'
  // rows): each entry's particles, and its own copy of the pair's history, which it updates as
  // the row's owner does (the same inputs, so the same bits) without reading the owner's copy
  // while that is being written. Built with the ranges (index_ranges).
  struct Ghosts {
    std::vector<std::int32_t> owner, partner;
    core::LineVector<double> hx, hy, hz;
    core::LineVector<std::uint8_t> touched;
    std::int32_t below = 0;
  };
  std::vector<Ghosts> ghosts_;
  // Per range, ascending: its particles whose motion another range's pair loop reads (owners
  // of rows with a partner elsewhere, and its ghosts' partners), the only ones whose motion_
  // records the drift writes: writing every particle's record cost two threads about 5 cycles
  // a particle-step, 9 % of the step (paper L2). exported_ marks them while the lists are made.
  std::vector<std::vector<std::int32_t>> export_idx_;
  std::vector<std::uint8_t> exported_;
  void clear_ghosts(std::size_t nt);
  std::vector<std::int32_t> row_lo_, row_hi_;  // per row of the list: see fill_owners
  // Per range: its step jobs' times since the last balance (the last kSteps of them), and its
  // share of the work model's total (balance_ranges moves the shares towards the ranges'
  // measured speeds). Balanced on the median step, not the sum: a shared machine stalls a
  // vCPU now and then for 30 to 65 us (6 to 8 % of the steps of a lone one-thread run here,
  // 2.6 to 3.6 % of its time), which a sum counts as a slower range, and the next split was
  // then off by as much the other way.
  struct alignas(64) RangeTime {
    static constexpr std::size_t kSteps = 256;
    std::array<double, kSteps> step_s;
    std::size_t n = 0;  // steps timed (the last kSteps kept, cyclically)
    void add(double s) { step_s[n++ % kSteps] = s; }
    double median() {  // of the kept steps; reorders them
      const std::size_t k = std::min(n, kSteps);
      std::nth_element(step_s.begin(), step_s.begin() + k / 2, step_s.begin() + k);
      return step_s[k / 2];
    }
  };
  std::vector<RangeTime> range_s_;
  std::vector<double> share_;
  // What a range's job writes besides its particles, read by the calling thread after it:
  // each range's in cache lines of its own (side by side in one line, each write took the
  // line from the core that wrote it last), its vectors' blocks too, as the batches', the
  // ghosts' and the list's (core::LineVector: whole lines, where malloc put two ranges' small
  // blocks in one line): two threads 1.019x (paper L2, 10 paired rounds, 10 won; one thread
  // 0.996, 8 rounds, 3 won), on top of the particle columns' lines.
  struct alignas(64) RangeOut {
    double max_overlap = 0;  // the largest overlap / smaller diameter of its pairs
    double vmax2 = 0;        // the largest squared speed of its particles but sub-stepped ones
    std::array<std::int32_t, 2> layer_span{};  // its first and last layer (drift_range)
    // Its contacts' (z_i, z_j, fx, fz) for the plane sums (not the last range's: it adds its
    // own), added after the pair loop from the last range down, the pair loop's order on one
    // thread.
    core::LineVector<std::array<double, 4>> plane_rec;
    core::LineVector<double> lid_vals;  // the lid's terms, in index order
    // Per layer: the sum of streamwise drifts and the largest squared deviation from the
    // predicted drift, measured while the particles are moved (one pass, no second read).
    // Sums of drifts rounded to a grid (on_grid in geometry.h): exact, so the same for any
    // split of the particles into ranges, and so the same rebuilds (see bounds_).
    core::LineVector<double> layer_sum, layer_dev;
  };
  std::vector<RangeOut> range_out_;
  std::vector<std::vector<std::int32_t>> lid_idx_;  // per range: the lid's particles, ascending
  std::vector<std::vector<double>> permute_tmp_;    // per thread, reused at every rebuild
  NeighborList spare_list_;                         // the list before last: reused buffers
  std::vector<std::int32_t> inv_perm_;              // rebuild: each old index's new one
  std::vector<double> work_;                        // balance_ranges' work, then its sums
  std::vector<std::uint8_t> search_flags_;          // per particle, rebuilt at every rebuild
  std::vector<std::vector<std::int32_t>> search_parts_;  // per search part: its partners
  // Per range: the pair loop's batch of touching pairs (ContactBatch in system.cpp).
  std::vector<core::LineVector<double>> batch_;
  std::vector<core::LineVector<std::int32_t>> batch_idx_;
  // Per list entry: the particle whose row it is in (so that the pair loop runs over entries,
  // not rows); per range: its runs of entries [runs_[t][2q], runs_[t][2q+1]), which are its
  // rows less a sub-stepped particle's. Both rebuilt with the ranges.
  core::LineVector<std::int32_t> owner_;
  // Per list entry: 1 where the pair touched when last evaluated, so may have a history
  // (derived from the histories at every rebuild and restore, then kept by the pair loop).
  core::LineVector<std::uint8_t> touched_;
  std::vector<std::vector<std::int32_t>> runs_;
  // Per particle: 1 where step() kicks and drifts it and the force pass adds its body forces,
  // 0 for a wall (the lid's move with the lid) or a sub-stepped particle: a mask for selects,
  // so that those loops have no branch and vectorise.
  Particles::Column free_;
  core::LineVector<double> xyzr_buf_, motion_buf_;  // pack_positions' arrays
  double* xyzr_[2] = {nullptr, nullptr};            // into xyzr_buf_
  double* motion_[2] = {nullptr, nullptr};          // into motion_buf_
  int cur_ = 0;                                     // the current copies
  bool packed_ = false;  // whether xyzr_ holds every particle's current position
  // Sub-stepped particles (multiple time stepping), in index order; derived from the roles.
  int substeps_ = 1;
  std::vector<std::int32_t> fast_;
  std::vector<std::int32_t> fast_slot_;        // per particle: its place in fast_, or -1
  std::vector<std::array<double, 6>> fast_f_;  // force and torque at the latest sub-step
  std::vector<double> fast_dev_;               // largest squared deviation over the sub-steps
  std::vector<Spill> fast_raw_;                // each sub-step's force on a partner, weighted 1/n
  std::vector<Spill> fast_avg_;                // those summed per partner: this step's average
  std::vector<Spill> fast_spill_;              // what the partners get at the end of the step
  std::vector<double> fast_planes_;            // fx then fz per plane at the end of the step
  PlaneForces* fast_planes_target_ = nullptr;
  double fast_lid_fz_ = 0, fast_overlap_ = 0, fast_vmax_ = 0, fast_reach_r_m_ = 0;
  struct FastSaved {
    std::vector<double> kin;   // x y z vx vy vz wx wy wz fx fy fz tx ty tz per fast particle
    std::vector<double> hist;  // hx hy hz of their list rows
  } fast_saved_;
  // Horizontal layers of the rebuild test, by each particle's position at the last rebuild
  // (derived from the state, so restore() recomputes them). big_ lists the particles larger
  // than the cells are sized for, with the number of layers their pairs may span.
  double layer_dz_m_ = 1;
  core::LineVector<std::int32_t> layer_;
  std::vector<std::pair<std::int32_t, int>> big_;
  int lid_lo_ = 0, lid_hi_ = -1;  // geometric layers the lid's particles sit in
  std::vector<int> layer_n_;
  bool grid_guard_ = false;        // whether a layer's sum could leave on_grid's exact range
  std::vector<int> layer_part_n_;  // assign_layers' counts per part of the particles
  std::vector<double> layer_total_sum_, layer_total_dev_;  // needs_rebuild's sums over ranges
  std::vector<double> layer_pred_;  // the drift each layer's deviations are measured against
};

}  // namespace segscale::dem
