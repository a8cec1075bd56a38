// What the analysis's nonlinear fits share: the member types Eigen's LevenbergMarquardt asks of
// a residual functor (a fit's residuals derive from LmResiduals and add inputs(), values(),
// operator() and df()), and the coefficient of determination every fit reports.
#pragma once

#include <Eigen/Dense>
#include <vector>

namespace segscale::analysis {

struct LmResiduals {
  using Scalar = double;
  using InputType = Eigen::VectorXd;
  using ValueType = Eigen::VectorXd;
  using JacobianType = Eigen::MatrixXd;
  enum { InputsAtCompileTime = Eigen::Dynamic, ValuesAtCompileTime = Eigen::Dynamic };
};

// 1 - SSR / SST over the fitted values y (1 when y has no spread).
inline double r_squared(double ssr, const std::vector<double>& y) {
  double mean = 0;
  for (double v : y) mean += v / double(y.size());
  double sst = 0;
  for (double v : y) sst += (v - mean) * (v - mean);
  return sst > 0 ? 1 - ssr / sst : 1;
}

}  // namespace segscale::analysis
