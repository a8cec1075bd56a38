#include "engine/analysis/validity.h"

#include <algorithm>
#include <cmath>

namespace segscale::analysis {

std::vector<double> relative_errors(Law law, const FitResult& fit,
                                    const std::vector<ScalingSample>& samples) {
  std::vector<double> e;
  e.reserve(samples.size());
  for (const auto& s : samples) {
    double x, y;
    if (!law_xy(law, s, x, y) || y == 0) {
      e.push_back(NAN);
      continue;
    }
    const double model = fit.A * std::pow(s.size_ratio - 1, fit.B) * x;
    e.push_back((y - model) / y);
  }
  return e;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = p / 100.0 * double(v.size() - 1);
  const std::size_t lo = std::size_t(std::floor(pos)), hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (pos - double(lo)) * (v[hi] - v[lo]);
}

Validity validity_range(const std::vector<double>& I, const std::vector<double>& err,
                        const ValidityOptions& opt) {
  Validity out;
  out.tolerance = opt.tolerance;
  const double l0 = std::log10(opt.I_min), l1 = std::log10(opt.I_max);
  const int nb = std::max(1, int(std::round((l1 - l0) * opt.bins_per_decade)));
  std::vector<std::vector<double>> members(nb);
  for (std::size_t i = 0; i < I.size(); ++i) {
    if (!(I[i] > 0) || !std::isfinite(err[i])) continue;
    const int k = int(std::floor((std::log10(I[i]) - l0) / (l1 - l0) * nb));
    if (k >= 0 && k < nb) members[k].push_back(err[i]);
  }
  for (int k = 0; k < nb; ++k) {
    ErrorBin b;
    b.I_lo = std::pow(10.0, l0 + (l1 - l0) * k / nb);
    b.I_hi = std::pow(10.0, l0 + (l1 - l0) * (k + 1) / nb);
    b.n = int(members[k].size());
    if (b.n > 0) {
      double m = 0;
      for (double x : members[k]) m += x / b.n;
      b.mean = m;
      b.p10 = percentile(members[k], 10);
      b.p90 = percentile(members[k], 90);
    } else {
      b.mean = b.p10 = b.p90 = NAN;
    }
    out.bins.push_back(b);
  }
  // Widest contiguous run of good bins (ties: the lower one).
  int best_lo = -1, best_len = 0;
  for (int k = 0; k < nb;) {
    auto good = [&](int q) {
      return out.bins[q].n >= opt.min_samples && std::abs(out.bins[q].mean) <= opt.tolerance;
    };
    if (!good(k)) {
      ++k;
      continue;
    }
    int e = k;
    while (e < nb && good(e)) ++e;
    if (e - k > best_len) best_len = e - k, best_lo = k;
    k = e;
  }
  if (best_len > 0) {
    out.found = true;
    out.I_lo = out.bins[best_lo].I_lo;
    out.I_hi = out.bins[best_lo + best_len - 1].I_hi;
  }
  return out;
}

}  // namespace segscale::analysis
