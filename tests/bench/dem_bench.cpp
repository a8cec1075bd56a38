// DEM throughput benchmark (not a test): particle-steps per second of the sheared phase of a
// preset, at several thread counts, and optionally the identical state written out for
// LIGGGHTS and LAMMPS so that tests/bench/dem_vs_reference.sh can time them on the same
// machine. Preparation uses springs no stiffer than the quick scale's (dt auto) to keep it
// short; the state is then sheared with the preset's own contact law and dt, first for
// --relax-s (kept with --prepared), then for a warm-up before timing.
//
//   dem_bench [--preset L2] [--scale paper] [--threads 1,2] [--steps 2000] [--warmup 1000]
//             [--reference-dir DIR] [--tile NX,NY] [--skin M] [--substeps N|auto]
//             [--prepared FILE] [--wide on|4|off] [--relax-s S] [--length-m M]
// (--help prints that; a bad argument stops it with exit 2, naming the option.)
// --tile replicates the prepared cell NX x NY times along the periodic x and y (a cell NX*NY
// times the volume, prepared in the time of one): the cost-per-particle-step curve. The
// replicas start with an empty contact history, which a throughput figure does not notice.
// --length-m sets the cell's streamwise length (the preset's physics in a shorter or longer
// cell): the quick scale's 12 mm with the paper's springs and dt is the small end of the
// cost-per-particle-step curve, the quick scale itself being other physics (springs 100 times
// softer, dt 11 times longer: more contacts a particle and a rebuild every 20 steps).
// --substeps sub-steps the intruder (multiple time stepping) instead of lowering the whole
// cell's dt where the stability check refuses the preset's dt. Each line also gives simulated
// seconds per wall-clock second, the figure that compares runs at different dt.
// Each run also reports the process's peak resident memory per particle, and a hash of the
// final positions and velocities: an optimisation that claims to keep the arithmetic must
// leave it unchanged for the same preset, steps and thread count.
// --wide 4 runs the pair loop's distance test four entries at a time where the CPU could take
// eight (AVX-512), --wide off one at a time: the same bits, for timing one against another.
// --relax-s S (default 0.06 s, simulated) is why the timed steps see a sheared bed, not a gas:
// a bed settled on the soft springs overlaps about 100 times deeper than on the paper's, and
// on those it pops up at the first step; its contacts fall from about 2 a particle to 0.03 and
// take 35 to 40 ms of shear to come back (paper L2). The first twelve benchmark rounds timed the
// first 1,000 to 4,000 steps after the switch: about 0.1 contacts a particle, where a bed settled
// on the paper's springs shears with 2.6 (a step there costs 2.5 times as much). Each run prints
// the contacts a particle at its start, the figure that says which bed it timed.
// --prepared FILE keeps the prepared cell (before --skin and --tile) in FILE: the first run
// writes it, later runs of the same preset and scale read it and skip the half-minute
// preparation, so that paired A/B runs and callgrind's instruction counts see the same cell.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include "engine/dem/shear_cell.h"
#include "engine/scene/presets.h"
#include "engine/scene/stability.h"
#include "storage/snapshot_file.h"
#include "tests/bench/bench_args.h"

using namespace segscale;

namespace {

// Contacts a particle (each list entry whose spheres overlap, x and y periodic, counted for both
// its particles): which bed a run timed (a gas of grains flying apart costs a fraction of a
// dense sheared one).
double contacts_per_particle(const dem::System& s) {
  const auto& p = s.particles();
  const auto& nl = s.neighbors();
  const double L = s.length(), W = s.width();
  long long touching = 0;
  for (std::size_t i = 0; i + 1 < nl.start.size(); ++i) {
    for (auto k = nl.start[i]; k < nl.start[i + 1]; ++k) {
      const auto j = std::size_t(nl.partner[std::size_t(k)]);
      double dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j];
      dx -= L * std::round(dx / L), dy -= W * std::round(dy / W);
      const double dz = p.z[i] - p.z[j], rr = p.radius[i] + p.radius[j];
      touching += dx * dx + dy * dy + dz * dz < rr * rr;
    }
  }
  return p.size() ? 2.0 * double(touching) / double(p.size()) : 0;
}

// FNV-1a over the bytes of the particles' positions and velocities.
std::uint64_t state_hash(const dem::Particles& p) {
  std::uint64_t h = 1469598103934665603ull;
  for (const auto* v : {&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.wx, &p.wy, &p.wz}) {
    const auto* b = reinterpret_cast<const unsigned char*>(v->data());
    for (std::size_t k = 0; k < v->size() * sizeof(double); ++k) h = (h ^ b[k]) * 1099511628211ull;
  }
  return h;
}

long peak_rss_kib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

// nx x ny copies of a prepared cell side by side along the periodic axes.
dem::ShearCellState tile(const dem::ShearCellState& s, double L, double W, int nx, int ny) {
  dem::ShearCellState t = s;
  const auto& p = s.system.p;
  dem::Particles q;
  for (int a = 0; a < nx; ++a) {
    for (int b = 0; b < ny; ++b) {
      for (std::size_t i = 0; i < p.size(); ++i) {
        q.x.push_back(p.x[i] + a * L), q.y.push_back(p.y[i] + b * W), q.z.push_back(p.z[i]);
        for (auto [dst, src] : {std::pair{&q.vx, &p.vx},
                                {&q.vy, &p.vy},
                                {&q.vz, &p.vz},
                                {&q.wx, &p.wx},
                                {&q.wy, &p.wy},
                                {&q.wz, &p.wz},
                                {&q.fx, &p.fx},
                                {&q.fy, &p.fy},
                                {&q.fz, &p.fz},
                                {&q.tx, &p.tx},
                                {&q.ty, &p.ty},
                                {&q.tz, &p.tz},
                                {&q.radius, &p.radius},
                                {&q.mass, &p.mass},
                                {&q.inv_mass, &p.inv_mass},
                                {&q.inv_inertia, &p.inv_inertia}})
          dst->push_back((*src)[i]);
        q.role.push_back(p.role[i]), q.species.push_back(p.species[i]);
      }
    }
  }
  const std::size_t n = q.x.size();
  t.system.p = std::move(q);
  // An empty list and reference positions a metre off: the first step rebuilds the list.
  t.system.list = dem::NeighborList{};
  t.system.list.start.assign(n + 1, 0);
  const auto& tp = t.system.p;
  t.system.ref_x.assign(tp.x.begin(), tp.x.end());
  t.system.ref_y.assign(tp.y.begin(), tp.y.end());
  t.system.ref_z.assign(tp.z.begin(), tp.z.end());
  for (auto& z : t.system.ref_z) z += 1.0;
  t.system.lid.mass_kg *= nx * ny;
  t.system.lid.load_n *= nx * ny;
  t.outputs.area_m2 *= nx * ny;
  return t;
}

void write_reference(const std::string& dir, const dem::ShearCell& cell, long long steps) {
  const auto& s = cell.scene();
  const auto& p = cell.system().particles();
  double zmin = 0, zmax = 0;
  for (std::size_t i = 0; i < p.size(); ++i) zmax = std::max(zmax, p.z[i] + p.radius[i]);
  zmax += 0.01;
  // Types: 1 bulk, 2 intruder, 3 bottom wall (not integrated), 4 lid (moves at u0).
  auto type_of = [&](std::size_t i) { return int(p.role[i]) + 1; };
  for (const bool lammps : {false, true}) {
    std::ofstream d(dir + (lammps ? "/lammps.data" : "/liggghts.data"));
    d.precision(17);
    d << "segscale state for the reference benchmark\n\n" << p.size() << " atoms\n4 atom types\n\n";
    d << "0 " << s.length_m << " xlo xhi\n0 " << s.width_m << " ylo yhi\n"
      << zmin - 0.005 << " " << zmax << " zlo zhi\n\nAtoms\n\n";
    for (std::size_t i = 0; i < p.size(); ++i) {
      // atom_style granular/sphere: id type diameter density x y z
      d << i + 1 << " " << type_of(i) << " " << 2 * p.radius[i] << " " << s.density_kgm3 << " "
        << p.x[i] << " " << p.y[i] << " " << p.z[i] << "\n";
    }
    d << "\nVelocities\n\n";
    for (std::size_t i = 0; i < p.size(); ++i) {
      d << i + 1 << " " << p.vx[i] << " " << p.vy[i] << " " << p.vz[i] << " " << p.wx[i] << " "
        << p.wy[i] << " " << p.wz[i] << "\n";
    }
  }
  const double skin = cell.system().snapshot().skin_m;
  // Identical in both inputs: time step, groups, gravity, integration, the moving lid, the run.
  auto run_section = [&](std::ostream& in) {
    in << "timestep " << s.dt_s << "\n"
       << "group free type 1 2\ngroup lid type 4\n"
       << "fix gravi free gravity " << s.gravity_mps2 << " vector 0.0 0.0 -1.0\n"
       << "fix integr free nve/sphere\n"
       << "fix lidmove lid move linear " << s.u0_mps << " 0.0 0.0\n"
       << "thermo 1000\nrun " << steps << "\n";
  };
  {
    std::ofstream in(dir + "/in.liggghts");
    in << "atom_style granular\natom_modify map array\nboundary p p f\nnewton off\n"
          "communicate single vel yes\nunits si\nprocessors * 1 1\n"
          "read_data liggghts.data\n"
       << "neighbor " << skin << " bin\nneigh_modify delay 0\n"
       << "fix m1 all property/global kn peratomtypepair 4";
    for (int k = 0; k < 16; ++k) in << " " << s.kn_npm;
    in << "\nfix m2 all property/global kt peratomtypepair 4";
    for (int k = 0; k < 16; ++k) in << " " << s.kt_npm;
    in << "\nfix m3 all property/global gamman peratomtypepair 4";
    for (int k = 0; k < 16; ++k) in << " " << s.gamma_n;
    in << "\nfix m4 all property/global gammat peratomtypepair 4";
    for (int k = 0; k < 16; ++k) in << " " << s.gamma_t;
    in << "\nfix m5 all property/global coefficientFriction peratomtypepair 4";
    for (int k = 0; k < 16; ++k) in << " " << s.friction;
    in << "\npair_style gran model hooke/stiffness tangential history limitForce on\n"
          "pair_coeff * *\n";
    run_section(in);
  }
  {
    std::ofstream in(dir + "/in.lammps");
    in << "atom_style sphere\natom_modify map array\nboundary p p f\nnewton off\n"
          "comm_modify vel yes\nunits si\nprocessors * 1 1\n"
          "read_data lammps.data\n"
       << "neighbor " << skin << " bin\nneigh_modify delay 0\n"
       << "pair_style gran/hooke/history " << s.kn_npm << " " << s.kt_npm << " " << s.gamma_n << " "
       << s.gamma_t << " " << s.friction << " 1\npair_coeff * *\n";
    run_section(in);
  }
}

constexpr const char* kUsage =
    "usage: dem_bench [--preset L2] [--scale paper] [--threads 1,2] [--steps 2000] "
    "[--warmup 1000]\n"
    "                 [--reference-dir DIR] [--tile NX,NY] [--skin M] [--substeps N|auto]\n"
    "                 [--prepared FILE] [--wide on|4|off] [--relax-s S] [--length-m M]\n";

}  // namespace

int main(int argc, char** argv) {
  std::string preset = "L2", scale = "paper", threads_arg = "1,2", ref_dir;
  long long steps = 2000, warmup = 1000;
  double relax_s = 0.06;
  double skin_override = 0;  // m; 0: ShearCell's rule
  double length_m = 0;       // 0: the preset's
  std::string substeps, prepared, wide = "on";
  bench::Args args(
      "dem_bench", kUsage,
      {"--preset", "--scale", "--threads", "--steps", "--warmup", "--reference-dir", "--skin",
       "--substeps", "--prepared", "--wide", "--relax-s", "--length-m", "--tile"});
  if (int rc = 0; !args.parse(argc, argv, rc)) return rc;
  preset = args.text("--preset", preset), scale = args.text("--scale", scale);
  threads_arg = args.text("--threads", threads_arg), ref_dir = args.text("--reference-dir", "");
  substeps = args.text("--substeps", ""), prepared = args.text("--prepared", "");
  wide = args.text("--wide", wide);
  if (!args.number("--steps", steps, 1LL) || !args.number("--warmup", warmup, 0LL) ||
      !args.number("--skin", skin_override, 1e-9, 1.0) ||
      !args.number("--relax-s", relax_s, 0.0, 10.0) ||  // simulated seconds
      !args.number("--length-m", length_m))
    return 2;
  std::vector<int> tiles{1, 1};
  if (args.has("--tile") &&
      (!bench::Args::parse_list(args.text("--tile", ""), tiles, 1, 64) || tiles.size() != 2)) {
    std::cerr << "dem_bench: --tile " << args.text("--tile", "")
              << ": NX,NY, two whole numbers from 1 to 64\n";
    return 2;
  }
  const int tile_x = tiles[0], tile_y = tiles[1];
  std::vector<int> threads;
  if (!bench::Args::parse_list(threads_arg, threads, 1, 256)) {
    std::cerr << "dem_bench: --threads " << threads_arg
              << ": comma-separated thread counts, 1 to 256\n";
    return 2;
  }
  if (wide != "on" && wide != "off" && wide != "4") {
    std::cerr << "dem_bench: --wide " << wide << ": on (the widest the CPU has), 4 or off\n";
    return 2;
  }
  const int lanes = dem::set_distance_test_lanes(wide == "on" ? 8 : (wide == "4" ? 4 : 1));
  auto scene_r = dem_preset(preset, scale);
  if (!scene_r.is_ok()) {
    std::cerr << "dem_bench: " << scene_r.status().message() << "\n";
    return 2;
  }
  DemScene scene = scene_r.value();
  if (length_m != 0) {
    scene.length_m = length_m;
    if (const auto problems = validate(scene); !problems.empty()) {
      std::cerr << "dem_bench: --length-m " << length_m << ": " << problems.front().message << "\n";
      return 2;
    }
  }
  if (substeps == "auto")
    scene.intruder_substeps_auto = true;
  else if (!substeps.empty())
    scene.intruder_substeps = std::atoi(substeps.c_str());
  scene.dt_auto = scene.dt_auto || !analyse_stability(scene).runnable;
  scene.duration_s = 1e3;  // never reached: the benchmark stops after its steps
  DemScene soft = scene;
  // As soft as the quick scale at most (a quick scene is prepared as it is).
  soft.kn_npm = std::min(soft.kn_npm, 8.1e3), soft.kt_npm = std::min(soft.kt_npm, 8.6e3);
  soft.dt_auto = true;
  soft.settle_s = 0.4;
  char relax_tag[64];
  std::snprintf(relax_tag, sizeof relax_tag, ", relaxed %g s", relax_s);
  char length_tag[64] = "";
  if (length_m != 0) std::snprintf(length_tag, sizeof length_tag, ", %g m long", length_m);
  const std::string tag = "dem_bench " + preset + "/" + scale + length_tag + relax_tag;
  dem::ShearCellState state;
  if (auto cached = prepared.empty() ? Result<dem::ShearCellState>(Status(Code::kNotFound, ""))
                                     : storage::read_snapshot(prepared, tag);
      cached.is_ok()) {
    state = std::move(cached).value();
    std::printf("# prepared cell read from %s\n", prepared.c_str());
  } else {
    dem::ShearCell prep(soft, 2);
    if (auto st = prep.prepare(nullptr, {}); !st.is_ok()) {
      std::cerr << "dem_bench: preparation failed: " << st.message() << "\n";
      return 4;
    }
    state = prep.snapshot();
    // The preset's own springs and dt from here on: sheared for relax_s, until the bed that
    // popped at the switch has settled back into a dense sheared flow (see --relax-s).
    if (relax_s > 0) {
      dem::ShearCell relax(scene, 2);
      relax.restore(state);
      const auto relax_steps = std::max(1LL, std::llround(relax_s / relax.scene().dt_s));
      if (auto st = relax.shear(nullptr, {}, relax_steps); !st.is_ok()) {
        std::cerr << "dem_bench: relaxation failed: " << st.message() << "\n";
        return 4;
      }
      state = relax.snapshot();
      state.outputs.samples.clear(), state.outputs.intruder.clear();  // the relaxation's own
    }
    if (!prepared.empty()) {
      if (auto st = storage::write_snapshot(prepared, state, tag); !st.is_ok()) {
        std::cerr << "dem_bench: " << st.message() << "\n";
        return 4;
      }
    }
  }
  // The skin the production scene would use (ShearCell's rule), not the soft preparation's.
  // with_resolved_dt is the scene a ShearCell resolves (dt, sub-steps), without building one.
  const double skin = dem::shear_cell_skin_m(with_resolved_dt(scene));
  state.system.skin_m = skin_override > 0 ? skin_override : skin;
  if (tile_x > 1 || tile_y > 1) {
    state = tile(state, scene.length_m, scene.width_m, tile_x, tile_y);
    scene.length_m *= tile_x, scene.width_m *= tile_y;
  }

  const DemScene resolved = with_resolved_dt(scene);
  std::printf(
      "# %s/%s: %zu particles, dt = %.3g s, intruder sub-steps %d, %lld warm-up + %lld timed "
      "steps after %g s of relaxation; distance test %s\n",
      preset.c_str(), scale.c_str(), state.system.p.size(), resolved.dt_s,
      resolved.intruder == Intruder::kNone ? 1 : resolved.intruder_substeps, warmup, steps, relax_s,
      lanes == 8 ? "eight entries at a time (AVX-512)"
                 : (lanes == 4 ? "four entries at a time (AVX2)" : "one entry at a time"));
  const long rss_before_kib = peak_rss_kib();  // the preparation's cell and the libraries
  std::printf("%-8s %-12s %-16s %-10s %-19s %s\n", "threads", "wall_s", "particle_steps/s",
              "rebuilds", "simulated_s/wall_s", "state_hash");
  for (int t : threads) {
    dem::ShearCell cell(scene, t);
    cell.restore(state);
    if (auto st = cell.shear(nullptr, {}, warmup); !st.is_ok()) {
      std::cerr << "dem_bench: warm-up failed: " << st.message() << "\n";
      return 4;
    }
    if (!ref_dir.empty() && t == threads.front()) write_reference(ref_dir, cell, steps);
    // The same at every thread count (the same bits), so counted and printed once.
    const double contacts = t == threads.front() ? contacts_per_particle(cell.system()) : 0;
    const long long r0 = cell.system().rebuilds();
    const auto ts0 = cell.system().thread_stats();
    const auto t0 = std::chrono::steady_clock::now();
    if (auto st = cell.shear(nullptr, {}, steps); !st.is_ok()) {
      std::cerr << "dem_bench: run failed: " << st.message() << "\n";
      return 4;
    }
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    auto ts = cell.system().thread_stats();
    ts.jobs -= ts0.jobs, ts.wall_s -= ts0.wall_s, ts.busy_s -= ts0.busy_s;
    std::printf("%-8d %-12.3f %-16.4g %-10lld %-19.4g %016llx\n", t, el,
                double(cell.particle_count()) * steps / el, cell.system().rebuilds() - r0,
                steps * resolved.dt_s / el,
                static_cast<unsigned long long>(state_hash(cell.system().particles())));
    if (t == threads.front())
      std::printf("# the timed steps began with %.2f contacts a particle\n", contacts);
    if (ts.jobs > 0) {
      // Outside the jobs the stepping thread works alone (the rebuild's serial parts, the lid).
      std::printf(
          "# %d threads: %.2f jobs a step, %.1f %% of the run in them; threads idle %.1f %% of "
          "the jobs' time (start, imbalance, join)\n",
          t, double(ts.jobs) / double(steps), 100 * ts.wall_s / el, 100 * ts.idle_share(t));
    }
  }
  // Peak resident memory of the process against the particle count: the whole-process figure,
  // and what the timed cells added on top of the preparation (state, lists, history, scratch).
  const long rss = peak_rss_kib();
  std::printf(
      "# peak RSS %ld KiB: %.0f bytes per particle (process), %.0f added by the timed "
      "cell\n",
      rss, 1024.0 * rss / state.system.p.size(),
      1024.0 * std::max(0L, rss - rss_before_kib) / state.system.p.size());
  return 0;
}
