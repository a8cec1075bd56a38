#include "engine/analysis/study.h"

#include <cmath>

namespace segscale::analysis {

std::vector<ScalingSample> pool_samples(const std::vector<IntruderRun>& runs) {
  std::vector<ScalingSample> out;
  for (const auto& r : runs) {
    for (const auto& c : r.checkpoints) {
      ScalingSample s{};
      s.size_ratio = r.size_ratio;
      s.w_seg_mps = c.w_seg_mps;
      s.shear_rate_per_s = c.shear_rate_per_s;
      s.pressure_pa = c.pressure_pa;
      s.shear_stress_pa = c.shear_stress_pa;
      s.inertial_number = c.inertial_number;
      s.dbar_m = c.dbar_m;
      s.density_kgm3 = r.density_kgm3;
      s.gravity_mps2 = r.gravity_mps2;
      out.push_back(s);
    }
  }
  return out;
}

StudyResult analyse_study(const std::vector<IntruderRun>& runs, const ValidityOptions& opt) {
  StudyResult out;
  const auto samples = pool_samples(runs);
  out.samples = int(samples.size());
  std::vector<double> I;
  for (const auto& s : samples) {
    I.push_back(s.inertial_number);
    out.size_ratio.push_back(s.size_ratio);
  }
  out.inertial_number = I;
  for (const Law law : {Law::kPressure, Law::kInertial, Law::kStress}) {
    LawResult lr;
    auto fit = fit_law(law, samples);
    if (!fit.is_ok()) {
      lr.why_not = fit.status().message();
    } else {
      lr.fitted = true;
      lr.fit = fit.value();
      lr.rel_err = relative_errors(law, lr.fit, samples);
      lr.validity = validity_range(I, lr.rel_err, opt);
      for (const auto& smp : samples) {
        double x = NAN, y = NAN;
        if (!law_xy(law, smp, x, y)) x = y = NAN;
        lr.x.push_back(x), lr.y.push_back(y);
      }
    }
    out.laws[law] = lr;
  }
  return out;
}

}  // namespace segscale::analysis
