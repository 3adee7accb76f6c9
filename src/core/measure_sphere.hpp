#pragma once
// PFC-style measurement spheres (thesis section 6.2.2, appendix E.3): the average stress, porosity, principal
// stresses, maximum shear stress and strain rate of the balls inside a sphere.
//
// Everything is built from LINEAR sums over the balls (sphere_shares), which each rank computes over the balls
// it owns as exact FixedSums, so their total over ranks has the same bits on any number of ranks; the nonlinear
// part (evaluate_sphere) is applied once, to the totals. Pure functions: no MPI, no System.
//
// Conventions:
//  - Sign: tension positive, compression negative (PFC's). A ball's stress is
//      sigma^(p) = (1/V_p) sum_c (x_c - x_p) (x) F_c,   F_c the force acting ON the ball at contact c,
//    i.e. the -(1/V_p) sum (x_c - x_p) (x) F_c of PFC with F_c the force the ball exerts. A bed under gravity
//    has sigma_zz < 0. Only the symmetric part is kept (the antisymmetric part is the net contact moment).
//    Ball-ball contacts (dashpots included), the force part of parallel bonds (A.7.12; a bond's moment is a
//    couple and adds no force) and ball-wall contacts count; gravity, a body force, does not.
//  - A ball is in the sphere when its centre is (|x - c| < R). Such balls give the stress (E.3.1), the count
//    and the strain rate. The porosity uses the exact volume each ball shares with the sphere (the closed-form
//    lens of two spheres), summed over every ball that reaches into it: n = 1 - sum V_lens / V_sphere.
//  - E.3.1: sigma_bar = (1 - n) / sum V_p * sum sigma^(p) V_p, over the balls whose centre is inside.
//  - Principal stresses sigma_1 >= sigma_2 >= sigma_3 (sigma_1 the algebraic maximum), tau_max = (sigma_1 -
//    sigma_3) / 2 (E.3.3).
//  - Strain rate: the velocity gradient L_ij = dv_i/dx_j of the least-squares affine fit v = vbar + L (x - xbar)
//    over the balls in the sphere, L = [sum (v - vbar)(x)(x - xbar)] [sum (x - xbar)(x)(x - xbar)]^-1; the strain
//    rate is sym(L), the volumetric rate its trace. Undefined (NaN) with fewer than 4 balls or when they lie
//    (nearly) in a plane.
#include <array>
#include <cstddef>
#include <string>
#include <vector>

#include "core/fixed_sum.hpp"
#include "core/vec3.hpp"

namespace dem {

using Sym3 = std::array<double, 6>;  // xx, yy, zz, xy, xz, yz

// Layout of the linear sums of one sphere. Positions are taken relative to the sphere's centre, so the second
// moments do not lose digits to a far origin.
namespace sphere_sum {
inline constexpr std::size_t kCount = 0;         // balls whose centre is inside
inline constexpr std::size_t kWithStress = 1;    // of those, the balls whose stress was computed this step
inline constexpr std::size_t kVolume = 2;        // sum V_p of the balls inside (m^3)
inline constexpr std::size_t kLensVolume = 3;    // sum of the volumes the balls share with the sphere (m^3)
inline constexpr std::size_t kX = 4;             // sum (x - c), 3
inline constexpr std::size_t kV = 7;             // sum v, 3
inline constexpr std::size_t kXX = 10;           // sum (x - c)(x)(x - c), 6 (Sym3 order)
inline constexpr std::size_t kVX = 16;           // sum v (x) (x - c), 9, row-major: [3 i + j] = v_i x_j
inline constexpr std::size_t kStressVolume = 25; // sum sigma^(p) V_p, 6 (Sym3 order, N m)
inline constexpr std::size_t kSize = 31;
}  // namespace sphere_sum

// Volume shared by a sphere of radius R and a ball of radius r whose centres are d apart (closed form).
double sphere_ball_overlap_volume(double R, double r, double d);

// Adds one ball to the linear sums `sums` (size sphere_sum::kSize) of the sphere (centre, R). `stress_volume` is
// the ball's sigma^(p) V_p (N m), or nullptr when it was not computed.
void add_ball_to_sphere(std::vector<FixedSum>& sums, const Vec3& centre, double R, const Vec3& x, const Vec3& v,
                        double r, const Sym3* stress_volume);

struct SphereMeasure {
  Sym3 stress{};                    // sigma_bar (Pa), NaN when the balls' stresses were not computed
  std::array<double, 3> principal{};  // sigma_1 >= sigma_2 >= sigma_3 (Pa)
  double tau_max = 0.0;             // (E.3.3) (Pa)
  double porosity = 0.0;
  Sym3 strain_rate{};               // sym(L) (1/s)
  double volumetric_rate = 0.0;     // trace(L) (1/s)
  double balls = 0.0;
};

// The measure from the totals of the sums (sphere_sum layout) of a sphere of radius R.
SphereMeasure evaluate_sphere(const std::vector<double>& sums, double R);

// Eigenvalues of a symmetric tensor, descending.
std::array<double, 3> principal_values(const Sym3& s);

// L_ij = dv_i/dx_j (row-major) of the least-squares affine fit from the sums n, sum x, sum v, sum x(x)x (Sym3),
// sum v(x)x (row-major); all NaN when fewer than 4 points or the points are (nearly) coplanar.
std::array<double, 9> fit_velocity_gradient(double n, const Vec3& sx, const Vec3& sv, const Sym3& sxx,
                                            const std::array<double, 9>& svx);

// The columns of a sphere, named sphere.<name>.<suffix>, with their units, in the order sphere_columns gives.
struct ColumnName {
  std::string suffix, units;
};
const std::vector<ColumnName>& sphere_column_names();
std::vector<double> sphere_columns(const SphereMeasure& m);

}  // namespace dem
