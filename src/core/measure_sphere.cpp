// Measurement spheres: the linear sums over balls and the nonlinear measures of E.3.1-E.3.3 (see the header).
#include "core/measure_sphere.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Dense>

namespace dem {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double ball_volume(double r) { return 4.0 / 3.0 * kPi * r * r * r; }

Eigen::Matrix3d to_matrix(const Sym3& s) {
  Eigen::Matrix3d m;
  m << s[0], s[3], s[4],
       s[3], s[1], s[5],
       s[4], s[5], s[2];
  return m;
}

}  // namespace

// MathWorld "Sphere-Sphere Intersection": V = pi (R + r - d)^2 (d^2 + 2 d r - 3 r^2 + 2 d R + 6 r R - 3 R^2) / (12 d).
double sphere_ball_overlap_volume(double R, double r, double d) {
  if (d >= R + r) return 0.0;
  if (d <= std::abs(R - r)) return ball_volume(std::min(R, r));  // one inside the other
  const double h = R + r - d;
  return kPi * h * h * (d * d + 2.0 * d * r - 3.0 * r * r + 2.0 * d * R + 6.0 * r * R - 3.0 * R * R) / (12.0 * d);
}

void add_ball_to_sphere(std::vector<FixedSum>& s, const Vec3& centre, double R, const Vec3& x, const Vec3& v, double r,
                        const Sym3* stress_volume) {
  using namespace sphere_sum;
  const Vec3 dx = x - centre;
  const double d2 = norm2(dx);
  const double reach = R + r;
  if (d2 >= reach * reach) return;  // shares no volume with the sphere
  s[kLensVolume].add(sphere_ball_overlap_volume(R, r, std::sqrt(d2)));
  if (d2 >= R * R) return;  // centre outside: porosity only
  s[kCount].add(1.0);
  s[kVolume].add(ball_volume(r));
  for (int i = 0; i < 3; ++i) {
    s[kX + i].add(dx[i]);
    s[kV + i].add(v[i]);
    for (int j = 0; j < 3; ++j) s[kVX + 3 * i + j].add(v[i] * dx[j]);
  }
  s[kXX + 0].add(dx.x * dx.x);
  s[kXX + 1].add(dx.y * dx.y);
  s[kXX + 2].add(dx.z * dx.z);
  s[kXX + 3].add(dx.x * dx.y);
  s[kXX + 4].add(dx.x * dx.z);
  s[kXX + 5].add(dx.y * dx.z);
  if (stress_volume) {
    s[kWithStress].add(1.0);
    for (int k = 0; k < 6; ++k) s[kStressVolume + k].add((*stress_volume)[k]);
  }
}

std::array<double, 3> principal_values(const Sym3& s) {
  if (!std::all_of(s.begin(), s.end(), [](double v) { return std::isfinite(v); })) return {kNaN, kNaN, kNaN};
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(to_matrix(s), Eigen::EigenvaluesOnly);
  const Eigen::Vector3d e = es.eigenvalues();  // ascending
  return {e[2], e[1], e[0]};
}

std::array<double, 9> fit_velocity_gradient(double n, const Vec3& sx, const Vec3& sv, const Sym3& sxx,
                                            const std::array<double, 9>& svx) {
  std::array<double, 9> L;
  L.fill(kNaN);
  if (!(n >= 4.0)) return L;
  // Central second moments: A = sum (x - xbar)(x)(x - xbar), B = sum (v - vbar)(x)(x - xbar).
  Eigen::Matrix3d A = to_matrix(sxx), B;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      A(i, j) -= sx[i] * sx[j] / n;
      B(i, j) = svx[static_cast<std::size_t>(3 * i + j)] - sv[i] * sx[j] / n;
    }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(A, Eigen::EigenvaluesOnly);
  const double lo = es.eigenvalues()[0], hi = es.eigenvalues()[2];
  if (!(hi > 0.0) || !(lo > 1e-9 * hi)) return L;  // coplanar (or collinear) points: the fit is undetermined
  // L A = B, A symmetric: A L^T = B^T.
  const Eigen::Matrix3d Lm = A.ldlt().solve(B.transpose()).transpose();
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) L[static_cast<std::size_t>(3 * i + j)] = Lm(i, j);
  return L;
}

SphereMeasure evaluate_sphere(const std::vector<double>& s, double R) {
  using namespace sphere_sum;
  SphereMeasure m;
  m.balls = s[kCount];
  m.porosity = 1.0 - s[kLensVolume] / ball_volume(R);
  if (s[kWithStress] < s[kCount]) {
    m.stress.fill(kNaN);  // the force pass of this row did not compute the balls' stresses
  } else if (s[kVolume] > 0.0) {
    const double scale = (1.0 - m.porosity) / s[kVolume];  // (E.3.1)
    for (int k = 0; k < 6; ++k) m.stress[static_cast<std::size_t>(k)] = scale * s[kStressVolume + static_cast<std::size_t>(k)];
  }  // no ball inside: zero stress
  m.principal = principal_values(m.stress);
  m.tau_max = 0.5 * (m.principal[0] - m.principal[2]);  // (E.3.3)
  std::array<double, 9> svx;
  for (std::size_t k = 0; k < 9; ++k) svx[k] = s[kVX + k];
  const Sym3 sxx{s[kXX], s[kXX + 1], s[kXX + 2], s[kXX + 3], s[kXX + 4], s[kXX + 5]};
  const std::array<double, 9> L = fit_velocity_gradient(m.balls, {s[kX], s[kX + 1], s[kX + 2]}, {s[kV], s[kV + 1], s[kV + 2]}, sxx, svx);
  m.strain_rate = {L[0], L[4], L[8], 0.5 * (L[1] + L[3]), 0.5 * (L[2] + L[6]), 0.5 * (L[5] + L[7])};
  m.volumetric_rate = L[0] + L[4] + L[8];
  return m;
}

const std::vector<ColumnName>& sphere_column_names() {
  static const std::vector<ColumnName> names = {
      {"sigma_xx", "Pa"}, {"sigma_yy", "Pa"}, {"sigma_zz", "Pa"}, {"sigma_xy", "Pa"}, {"sigma_xz", "Pa"},
      {"sigma_yz", "Pa"}, {"sigma_1", "Pa"}, {"sigma_2", "Pa"}, {"sigma_3", "Pa"}, {"tau_max", "Pa"},
      {"porosity", "1"}, {"strain_rate_xx", "1/s"}, {"strain_rate_yy", "1/s"}, {"strain_rate_zz", "1/s"},
      {"strain_rate_xy", "1/s"}, {"strain_rate_xz", "1/s"}, {"strain_rate_yz", "1/s"},
      {"strain_rate_volumetric", "1/s"}, {"balls", "1"}};
  return names;
}

std::vector<double> sphere_columns(const SphereMeasure& m) {
  std::vector<double> c(m.stress.begin(), m.stress.end());
  c.insert(c.end(), m.principal.begin(), m.principal.end());
  c.push_back(m.tau_max);
  c.push_back(m.porosity);
  c.insert(c.end(), m.strain_rate.begin(), m.strain_rate.end());
  c.push_back(m.volumetric_rate);
  c.push_back(m.balls);
  return c;
}

}  // namespace dem
