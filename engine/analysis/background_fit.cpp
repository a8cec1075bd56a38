#include "engine/analysis/background_fit.h"

#include <Eigen/Dense>
#include <cmath>
#include <unsupported/Eigen/NonLinearOptimization>

#include "engine/analysis/least_squares.h"

namespace segscale::analysis {

Result<ShearFit> fit_shear_profile(const std::vector<double>& z, const std::vector<double>& g) {
  std::vector<double> zz, lg;
  for (std::size_t k = 0; k < z.size(); ++k) {
    if (std::isfinite(g[k]) && g[k] > 0) zz.push_back(z[k]), lg.push_back(std::log(g[k]));
  }
  const std::size_t n = zz.size();
  if (n < 3) return Status(Code::kFailed, "a shear-profile fit needs at least 3 sheared bins");
  Eigen::MatrixXd M(n, 2);
  Eigen::VectorXd y(n);
  for (std::size_t i = 0; i < n; ++i) M(i, 0) = 1, M(i, 1) = zz[i], y[i] = lg[i];
  const Eigen::Vector2d c = M.colPivHouseholderQr().solve(y);  // log g = a + b z
  const Eigen::VectorXd r = y - M * c;
  const double s2 = r.squaredNorm() / double(n - 2);
  const Eigen::Matrix2d cov = s2 * (M.transpose() * M).inverse();
  const double a = c[0], b = c[1];
  if (!(b > 0)) return Status(Code::kFailed, "the shear rate does not grow with height");
  ShearFit f;
  f.n = int(n);
  f.lambda_m = 1 / b;
  f.lambda_err = std::sqrt(cov(1, 1)) / (b * b);
  f.u0_mps = f.lambda_m * std::exp(a);
  // u0 = exp(a) / b: gradient (u0, -u0 / b) in (a, b), with their covariance.
  const Eigen::Vector2d grad(f.u0_mps, -f.u0_mps / b);
  f.u0_err = std::sqrt(grad.dot(cov * grad));
  const double mean = y.mean();
  const double sst = (y.array() - mean).square().sum();
  f.r_squared = sst > 0 ? 1 - r.squaredNorm() / sst : 1;
  return f;
}

namespace {
struct PhiResiduals : LmResiduals {
  const std::vector<double>&z, &phi;
  int inputs() const { return 3; }
  int values() const { return int(z.size()); }
  int operator()(const Eigen::VectorXd& p, Eigen::VectorXd& f) const {
    for (std::size_t i = 0; i < z.size(); ++i)
      f[i] = p[0] - p[1] * (1 - std::exp(z[i] / p[2])) - phi[i];
    return 0;
  }
  int df(const Eigen::VectorXd& p, Eigen::MatrixXd& j) const {
    for (std::size_t i = 0; i < z.size(); ++i) {
      const double e = std::exp(z[i] / p[2]);
      j(i, 0) = 1;
      j(i, 1) = -(1 - e);
      j(i, 2) = -p[1] * e * z[i] / (p[2] * p[2]);
    }
    return 0;
  }
};
}  // namespace

Result<SolidsFractionFit> fit_solids_fraction(const std::vector<double>& z,
                                              const std::vector<double>& phi) {
  std::vector<double> zz, pp;
  for (std::size_t k = 0; k < z.size(); ++k) {
    if (std::isfinite(phi[k]) && phi[k] > 0) zz.push_back(z[k]), pp.push_back(phi[k]);
  }
  const std::size_t n = zz.size();
  if (n < 4) return Status(Code::kFailed, "a solids-fraction fit needs at least 4 bins");
  PhiResiduals fn{{}, zz, pp};
  Eigen::VectorXd p(3);
  // Start: Phi_b at the bottom, a small dilation near the top over a tenth of the column.
  p << pp.front(), 1e-3, 0.1 * zz.back();
  Eigen::LevenbergMarquardt<PhiResiduals> lm(fn);
  lm.parameters.maxfev = 5000;
  lm.minimize(p);
  if (!p.allFinite()) return Status(Code::kFailed, "the solids-fraction fit did not converge");
  Eigen::VectorXd f(n);
  Eigen::MatrixXd J(n, 3);
  fn(p, f);
  fn.df(p, J);
  const double s2 = f.squaredNorm() / double(n > 3 ? n - 3 : 1);
  const Eigen::Matrix3d cov = s2 * (J.transpose() * J).inverse();
  SolidsFractionFit r;
  r.n = int(n);
  r.phi_b = p[0], r.phi_a = p[1], r.theta_m = p[2];
  r.phi_b_err = std::sqrt(cov(0, 0)), r.phi_a_err = std::sqrt(cov(1, 1)),
  r.theta_err = std::sqrt(cov(2, 2));
  r.r_squared = r_squared(f.squaredNorm(), pp);
  return r;
}

}  // namespace segscale::analysis
