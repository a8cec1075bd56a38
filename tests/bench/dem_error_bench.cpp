// Error against run time for DEM profiles (a benchmark, not a test). One sheared run of a
// preset: the statistical error of its time-averaged profiles (block averages) as the
// averaging window grows, next to the wall time that window cost; then the same scene at
// dt / 2, and how far the profiles move compared with their statistical error (timestep
// error). Prints two tables.
//
//   dem_error_bench [--preset L2] [--scale quick] [--duration 1.0] [--threads 2]
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "engine/analysis/profiles.h"
#include "engine/dem/shear_cell.h"
#include "engine/scene/presets.h"
#include "engine/scene/stability.h"
#include "tests/bench/bench_args.h"

using namespace segscale;

namespace {

struct Run {
  dem::DemOutputs raw;
  double shear_wall_s = 0, dt_s = 0;
};

Run run(DemScene s, int threads) {
  dem::ShearCell cell(s, threads);
  if (!cell.prepare(nullptr, {}).is_ok()) std::exit(4);
  const auto t0 = std::chrono::steady_clock::now();
  if (!cell.shear(nullptr, {}).is_ok()) std::exit(4);
  Run r;
  r.shear_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.raw = cell.outputs();
  r.dt_s = cell.scene().dt_s;
  return r;
}

analysis::ProfileOptions options(const DemScene& s, double skip) {
  analysis::ProfileOptions o;
  o.density_kgm3 = s.density_kgm3;
  o.bulk_diameter_m = s.bulk_diameter_m();
  o.small_diameter_m = s.small_diameter_m, o.large_diameter_m = s.large_diameter_m;
  o.mixture = s.is_mixture();
  o.skip_s = skip;
  return o;
}

// Mean over the interior bins (2 bins clear of each wall) of |err / value|.
double mean_rel(const std::vector<double>& v, const std::vector<double>& e) {
  double sum = 0;
  int n = 0;
  for (std::size_t k = 2; k + 3 < v.size(); ++k) {
    if (std::isfinite(v[k]) && std::isfinite(e[k]) && std::abs(v[k]) > 0)
      sum += std::abs(e[k] / v[k]), ++n;
  }
  return n ? sum / n : NAN;
}

}  // namespace

int main(int argc, char** argv) {
  std::string preset = "L2", scale = "quick";
  double duration = 1.0;
  int threads = 2;
  bench::Args args("dem_error_bench",
                   "usage: dem_error_bench [--preset L2] [--scale quick] [--duration 1.0] "
                   "[--threads 2]\n",
                   {"--preset", "--scale", "--duration", "--threads"});
  if (int rc = 0; !args.parse(argc, argv, rc)) return rc;
  preset = args.text("--preset", preset), scale = args.text("--scale", scale);
  if (!args.number("--duration", duration, 1e-3, 100.0) ||
      !args.number("--threads", threads, 1, 256))
    return 2;
  auto scene = dem_preset(preset, scale);
  if (!scene.is_ok()) {
    std::fprintf(stderr, "dem_error_bench: %s\n", scene.status().message().c_str());
    return 2;
  }
  DemScene s = scene.value();
  s.dt_auto = true;
  s.duration_s = duration;
  s.sample_every_s = duration / 200;
  const double skip = 0.1 * duration;
  const Run a = run(s, threads);
  std::printf("# %s/%s, %.3g s of shear at dt = %.3g s: %.1f s of wall time\n", preset.c_str(),
              scale.c_str(), duration, a.dt_s, a.shear_wall_s);
  std::printf("%-10s %-10s %-18s %-18s\n", "window_s", "wall_s", "rel_err_vx", "rel_err_pressure");
  for (const double frac : {0.125, 0.25, 0.5, 1.0}) {
    dem::DemOutputs part = a.raw;
    const double t_end = skip + frac * (duration - skip);
    std::erase_if(part.samples, [&](const dem::DemSample& x) { return x.t_s > t_end + 1e-12; });
    const auto p = analysis::time_average(part, options(s, skip));
    std::printf("%-10.4g %-10.3f %-18.3e %-18.3e\n", t_end - skip,
                a.shear_wall_s * t_end / duration, mean_rel(p.vx_mps, p.vx_mps_err),
                mean_rel(p.pressure_pa, p.pressure_pa_err));
  }
  DemScene half = s;
  half.dt_auto = false;
  half.dt_s = a.dt_s / 2;
  const Run b = run(half, threads);
  const auto pa = analysis::time_average(a.raw, options(s, skip));
  const auto pb = analysis::time_average(b.raw, options(half, skip));
  double worst = 0, mean_shift = 0;
  int n = 0;
  for (std::size_t k = 2; k + 3 < std::min(pa.z_m.size(), pb.z_m.size()); ++k) {
    const double d = pa.pressure_pa[k] - pb.pressure_pa[k];
    const double sig = std::hypot(pa.pressure_pa_err[k], pb.pressure_pa_err[k]);
    if (!std::isfinite(d) || !(sig > 0)) continue;
    worst = std::max(worst, std::abs(d) / sig);
    mean_shift += std::abs(d / pa.pressure_pa[k]), ++n;
  }
  std::printf("\n# timestep: dt = %.3g s (%.1f s wall) against dt/2 (%.1f s wall)\n", a.dt_s,
              a.shear_wall_s, b.shear_wall_s);
  std::printf(
      "mean |relative pressure change| = %.3e, largest change / combined statistical "
      "error = %.2f\n",
      n ? mean_shift / n : NAN, worst);
  return 0;
}
