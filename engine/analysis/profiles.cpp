#include "engine/analysis/profiles.h"

#include <algorithm>
#include <cmath>

namespace segscale::analysis {
namespace {

struct Accum {
  std::vector<double> sum, sum2;
  std::vector<int> n;
  explicit Accum(std::size_t nb) : sum(nb, 0), sum2(nb, 0), n(nb, 0) {}
  void add(std::size_t k, double v) {
    if (!std::isfinite(v)) return;
    sum[k] += v, sum2[k] += v * v, ++n[k];
  }
  void finish(std::vector<double>& mean, std::vector<double>& sd) const {
    mean.assign(sum.size(), NAN), sd.assign(sum.size(), NAN);
    for (std::size_t k = 0; k < sum.size(); ++k) {
      if (n[k] == 0) continue;
      mean[k] = sum[k] / n[k];
      sd[k] = n[k] > 1 ? std::sqrt(std::max(0.0, (sum2[k] - n[k] * mean[k] * mean[k]) / (n[k] - 1)))
                       : 0;
    }
  }
};

// Standard error of the mean of a time series from the scatter of `blocks` block means: the
// blocks, if longer than the correlation time, are nearly independent.
double block_error(const std::vector<double>& series, int blocks) {
  std::vector<double> v;
  for (double x : series) {
    if (std::isfinite(x)) v.push_back(x);
  }
  if (blocks < 2 || int(v.size()) < blocks) return NAN;
  const std::size_t len = v.size() / blocks;
  std::vector<double> means(blocks, 0);
  for (int b = 0; b < blocks; ++b) {
    for (std::size_t i = 0; i < len; ++i) means[b] += v[b * len + i] / len;
  }
  double m = 0;
  for (double x : means) m += x / blocks;
  double s2 = 0;
  for (double x : means) s2 += (x - m) * (x - m);
  return std::sqrt(s2 / (blocks - 1) / blocks);
}

}  // namespace

std::vector<double> shear_rate(const std::vector<double>& z, const std::vector<double>& vx) {
  const std::size_t n = vx.size();
  std::vector<double> g(n, NAN);
  std::size_t a = 0;
  while (a < n) {
    while (a < n && !std::isfinite(vx[a])) ++a;
    std::size_t b = a;
    while (b < n && std::isfinite(vx[b])) ++b;
    // [a, b) is a contiguous run of valid bins.
    if (b - a >= 2) {
      for (std::size_t k = a; k < b; ++k) {
        const std::size_t lo = k == a ? k : k - 1, hi = k + 1 == b ? k : k + 1;
        g[k] = std::abs((vx[hi] - vx[lo]) / (z[hi] - z[lo]));
      }
    }
    a = b;
  }
  return g;
}

double interpolate(const std::vector<double>& z, const std::vector<double>& f, double x) {
  if (z.empty()) return NAN;
  if (x <= z.front()) return f.front();
  if (x >= z.back()) return f.back();
  const auto it = std::upper_bound(z.begin(), z.end(), x);
  const std::size_t k = std::size_t(it - z.begin());
  const double t = (x - z[k - 1]) / (z[k] - z[k - 1]);
  return f[k - 1] + t * (f[k] - f[k - 1]);
}

Profile time_average(const dem::DemOutputs& raw, const ProfileOptions& opt) {
  const std::size_t nb = std::size_t(raw.bins);
  const double w = raw.bin_width_m, area = raw.area_m2;
  Profile out;
  out.z_m.resize(nb);
  for (std::size_t k = 0; k < nb; ++k) out.z_m[k] = (k + 0.5) * w;
  Accum vx(nb), gd(nb), pr(nb), ta(nb), ph(nb), in(nb), db(nb);
  std::vector<std::vector<double>> series_vx(nb), series_g(nb), series_p(nb), series_i(nb);
  for (const auto& s : raw.samples) {
    if (s.t_s < opt.skip_s) continue;
    ++out.samples;
    std::vector<double> v(nb, NAN);
    for (std::size_t k = 0; k < nb; ++k) {
      if (s.count[k] > 0) v[k] = s.sum_vx[k] / s.count[k];
    }
    const auto g = shear_rate(out.z_m, v);
    for (std::size_t k = 0; k < nb; ++k) {
      const double phi = s.volume_m3[k] / (area * w);
      double dbar = opt.bulk_diameter_m;
      if (opt.mixture && s.volume_m3[k] > 0) {
        const double fs = s.volume_small_m3[k] / s.volume_m3[k];
        dbar = fs * opt.small_diameter_m + (1 - fs) * opt.large_diameter_m;
      }
      const double p = s.plane_fz_n[k] / area;
      const double tau = -s.plane_fx_n[k] / area;  // grains above are dragged +x by the lid
      const double inertial = p > 0 ? g[k] * dbar / std::sqrt(p / opt.density_kgm3) : NAN;
      vx.add(k, v[k]), gd.add(k, g[k]), pr.add(k, p), ta.add(k, tau), ph.add(k, phi);
      in.add(k, inertial), db.add(k, dbar);
      series_vx[k].push_back(v[k]), series_g[k].push_back(g[k]), series_p[k].push_back(p);
      series_i[k].push_back(inertial);
    }
  }
  std::vector<double> unused;
  vx.finish(out.vx_mps, out.vx_mps_std);
  gd.finish(out.shear_rate_per_s, out.shear_rate_per_s_std);
  pr.finish(out.pressure_pa, out.pressure_pa_std);
  ta.finish(out.shear_stress_pa, out.shear_stress_pa_std);
  ph.finish(out.solids_fraction, out.solids_fraction_std);
  in.finish(out.inertial_number, out.inertial_number_std);
  db.finish(out.dbar_m, unused);
  out.vx_mps_err.resize(nb), out.shear_rate_per_s_err.resize(nb);
  out.pressure_pa_err.resize(nb), out.inertial_number_err.resize(nb);
  for (std::size_t k = 0; k < nb; ++k) {
    out.vx_mps_err[k] = block_error(series_vx[k], opt.blocks);
    out.shear_rate_per_s_err[k] = block_error(series_g[k], opt.blocks);
    out.pressure_pa_err[k] = block_error(series_p[k], opt.blocks);
    out.inertial_number_err[k] = block_error(series_i[k], opt.blocks);
  }
  return out;
}

Profile ensemble_average(const std::vector<Profile>& runs) {
  Profile out;
  if (runs.empty()) return out;
  std::size_t nb = runs.front().z_m.size();
  for (const auto& r : runs) nb = std::min(nb, r.z_m.size());
  out.z_m.assign(runs.front().z_m.begin(), runs.front().z_m.begin() + nb);
  out.runs = int(runs.size());
  auto column = [&](auto member, std::vector<double>& mean, std::vector<double>& sd) {
    Accum a(nb);
    for (const auto& r : runs) {
      for (std::size_t k = 0; k < nb; ++k) a.add(k, (r.*member)[k]);
    }
    a.finish(mean, sd);
  };
  std::vector<double> unused;
  column(&Profile::vx_mps, out.vx_mps, out.vx_mps_std);
  column(&Profile::shear_rate_per_s, out.shear_rate_per_s, out.shear_rate_per_s_std);
  column(&Profile::pressure_pa, out.pressure_pa, out.pressure_pa_std);
  column(&Profile::shear_stress_pa, out.shear_stress_pa, out.shear_stress_pa_std);
  column(&Profile::solids_fraction, out.solids_fraction, out.solids_fraction_std);
  column(&Profile::inertial_number, out.inertial_number, out.inertial_number_std);
  column(&Profile::dbar_m, out.dbar_m, unused);
  for (const auto& r : runs) out.samples += r.samples;
  // The ensemble's standard error of the mean: the spread across runs over sqrt(runs).
  const double sq = std::sqrt(double(runs.size()));
  auto se = [&](const std::vector<double>& sd) {
    std::vector<double> e(sd.size());
    for (std::size_t k = 0; k < sd.size(); ++k) e[k] = sd[k] / sq;
    return e;
  };
  out.vx_mps_err = se(out.vx_mps_std);
  out.shear_rate_per_s_err = se(out.shear_rate_per_s_std);
  out.pressure_pa_err = se(out.pressure_pa_std);
  out.inertial_number_err = se(out.inertial_number_std);
  return out;
}

}  // namespace segscale::analysis
