#include "server/jobs/dem_job.h"

#include <chrono>

namespace segscale::server {

void analyse_run(DemJobResult& r) {
  const auto& s = r.scene;
  analysis::ProfileOptions po;
  po.density_kgm3 = s.density_kgm3;
  po.small_diameter_m = s.small_diameter_m;
  po.large_diameter_m = s.large_diameter_m;
  po.bulk_diameter_m = s.bulk_diameter_m();
  po.mixture = s.is_mixture();
  // The first 10 % of the shear is the start-up of the flow profile, not steady shear.
  po.skip_s = 0.1 * s.duration_s;
  r.profile = analysis::time_average(r.raw, po);
  {
    // Background fits over the bins at least two bins clear of the bottom wall and the lid,
    // where the wall layers' own structure does not enter.
    std::vector<double> z, g, phi;
    const double top = r.raw.samples.empty() ? 0 : r.raw.samples.front().lid_z_m;
    const double w = r.raw.bin_width_m;
    for (std::size_t k = 0; k < r.profile.z_m.size(); ++k) {
      if (r.profile.z_m[k] < 2 * w + s.bulk_diameter_m() || r.profile.z_m[k] > top - 2 * w)
        continue;
      z.push_back(r.profile.z_m[k]);
      g.push_back(r.profile.shear_rate_per_s[k]);
      phi.push_back(r.profile.solids_fraction[k]);
    }
    if (auto f = analysis::fit_shear_profile(z, g); f.is_ok()) r.shear_fit = f.value();
    if (auto f = analysis::fit_solids_fraction(z, phi); f.is_ok())
      r.solids_fraction_fit = f.value();
  }
  if (s.intruder != Intruder::kNone) {
    std::vector<double> t, z;
    for (const auto& p : r.raw.intruder) t.push_back(p.t_s), z.push_back(p.z_m);
    analysis::CheckpointOptions co;
    co.spacing_m = s.bulk_diameter_m();
    co.direction = s.intruder == Intruder::kLarge ? +1 : -1;
    co.height_m = s.height_m;
    r.checkpoints = analysis::segregation_velocities(t, z, r.profile, co);
  } else {
    r.concentration = analysis::concentration_from_dem(r.raw, 2);
  }
}

Result<DemJobResult> run_dem_job(const DemScene& scene, int threads, const CancelToken* cancel,
                                 const ProgressSink& progress, const DemJobOptions& options) {
  DemJobResult r;
  r.stability = analyse_stability(scene);
  if (!r.stability.runnable) {
    std::string msg = "the scene cannot be integrated stably";
    for (const auto& p : r.stability.problems) msg += "; " + p;
    return Status(Code::kUnstable, msg);
  }
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  dem::ShearCell cell(scene, threads);
  if (options.resume) {
    cell.restore(*options.resume);
  } else if (auto st = cell.prepare(cancel, progress); !st.is_ok()) {
    return st;
  }
  const auto t1 = clock::now();
  const long long chunk =
      options.save_snapshot && options.snapshot_every_steps > 0 ? options.snapshot_every_steps : -1;
  while (!cell.finished()) {
    if (auto st = cell.shear(cancel, progress, chunk); !st.is_ok()) {
      // Stopped on request (or by the daemon's shutdown): keep the state reached, so a
      // resumed run loses nothing.
      if (st.code() == Code::kCancelled && options.save_snapshot)
        (void)options.save_snapshot(cell.snapshot());
      return st;
    }
    if (chunk > 0 && !cell.finished()) {
      if (auto st = options.save_snapshot(cell.snapshot()); !st.is_ok()) return st;
    }
  }
  const auto t2 = clock::now();
  r.scene = cell.scene();
  r.raw = cell.outputs();
  r.particles = cell.particle_count();
  r.steps = cell.shear_steps();
  r.threads = threads;
  r.prepare_wall_s = std::chrono::duration<double>(t1 - t0).count();
  r.shear_wall_s = std::chrono::duration<double>(t2 - t1).count();
  analyse_run(r);
  return r;
}

}  // namespace segscale::server
