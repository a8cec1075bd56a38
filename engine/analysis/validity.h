// Relative errors of a fitted law binned in the inertial number, and the I-range in which the
// law holds (MISSION.md section 5): the widest contiguous run of bins, each with at least
// min_samples samples, whose mean relative error (w_DEM - w_model) / w_DEM stays within the
// tolerance in magnitude.
#pragma once

#include <vector>

#include "engine/analysis/scaling_fit.h"

namespace segscale::analysis {

struct ErrorBin {
  double I_lo, I_hi;
  int n = 0;
  double mean = 0, p10 = 0, p90 = 0;  // of the relative error
};

struct ValidityOptions {
  double tolerance = 0.3;  // |mean relative error| allowed in a bin
  int min_samples = 5;
  double I_min = 1e-4, I_max = 1.0;
  int bins_per_decade = 4;
};

struct Validity {
  bool found = false;
  double I_lo = 0, I_hi = 0;
  double tolerance = 0;
  std::vector<ErrorBin> bins;
};

// Relative error of each sample under the fitted law (NaN for samples the law cannot take).
std::vector<double> relative_errors(Law law, const FitResult& fit,
                                    const std::vector<ScalingSample>& samples);

// Bins (I, relative error) pairs and finds the validity range.
Validity validity_range(const std::vector<double>& inertial_number,
                        const std::vector<double>& relative_error, const ValidityOptions& opt);

// p-th percentile (0..100) by linear interpolation between order statistics.
double percentile(std::vector<double> v, double p);

}  // namespace segscale::analysis
