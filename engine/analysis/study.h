// The study-level analysis over many intruder runs: pool the checkpoint samples of every run
// (each with its size ratio), fit the three scaling laws, and find each law's I-range of
// validity (MISSION.md section 5). Pure: the runs' data come in, fits and ranges go out.
#pragma once

#include <map>
#include <vector>

#include "engine/analysis/checkpoints.h"
#include "engine/analysis/scaling_fit.h"
#include "engine/analysis/validity.h"

namespace segscale::analysis {

struct IntruderRun {
  double size_ratio;
  double density_kgm3 = 2500, gravity_mps2 = 9.81;
  std::vector<Checkpoint> checkpoints;
};

struct LawResult {
  bool fitted = false;
  std::string why_not;  // when not fitted
  FitResult fit;
  Validity validity;
  // Per pooled sample (NaN where the sample cannot enter the law): the law's x and y and the
  // relative error (w_DEM - w_model) / w_DEM; for the scaling-collapse plot (paper Fig. 5).
  std::vector<double> x, y, rel_err;
};

struct StudyResult {
  std::map<Law, LawResult> laws;
  int samples = 0;
  std::vector<double> size_ratio, inertial_number;  // per pooled sample
};

std::vector<ScalingSample> pool_samples(const std::vector<IntruderRun>& runs);
StudyResult analyse_study(const std::vector<IntruderRun>& runs, const ValidityOptions& opt);

}  // namespace segscale::analysis
