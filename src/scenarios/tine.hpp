#pragma once
// The subsoiler tine of chapter 6 (section 6.1, eq. 6.2.1, appendix E.2): its walls from the [tine] keys,
// and the check that it does not start inside the balls.
//
// Geometry at t = 0 (x = travel, y = lateral, z = up; c = cos(rake_angle), s = sin(rake_angle)):
//   share tip edge  z = surface_z - depth,        x = start_x + share_length c,  y in y +- share_width / 2
//   share heel edge z = tip z + share_length s,   x = start_x (the shank's bottom front edge)
//   shank           x in [start_x - shank_width, start_x], y in y +- shank_thickness / 2,
//                   z from the heel up to surface_z + shank_height (four side walls, open top and bottom)
// The share is one flat rectangle sloping forward and down at the rake angle, so its tip edge is the lowest and
// foremost part of the tine. Every wall's vertices are listed so that its normal points out of the tine.
// "left" is +y (looking along +x with z up).
//
// Vibration (eq. 6.2.1): all five walls turn about the y axis through the pivot with Omega(t) = A w cos(w t);
// the pivot lies behind and above the tip, pivot = tip + (-pivot_height tan(angle), 0, pivot_height), so the
// tip's path is perpendicular to (tip - pivot) and its tangent makes vibrating_angle with the horizontal
// (section 2.1): forward-up / backward-down, starting backward-down at t = 0. r = |tip - pivot| =
// pivot_height / cos(angle), A = amplitude / r (arc length of the tip's swing = amplitude). The pivot is carried
// along by the translation (Wall: the centre of rotation moves with the wall).
#include <string>
#include <vector>

#include "core/spec.hpp"
#include "core/system.hpp"

namespace dem {

inline constexpr const char* kTineWallPrefix = "tine.";
// Beyond this angle amplitude the small-swing picture (a tip moving along a line at vibrating_angle) no longer
// holds: at 0.35 rad the tip's chord is 0.5 % shorter than its arc and the tangent turns 20 degrees.
inline constexpr double kMaxTineAngleAmplitude = 0.35;

// Fills tip, pivot, pivot_radius, angle_amplitude and crank_lever from the keys (crank_lever = 0 when
// amplitude = 0). Needs 0 <= vibrating_angle < 90 and rake_angle in (0, 90).
void derive_tine(TineSpec& tine);

// The five walls, in the order front, back, left, right, share, with their motion (velocity, pivot, angle
// amplitude and frequency when frequency > 0, start). Call derive_tine first.
std::vector<WallSpec> tine_walls(const TineSpec& tine);

// Empty when no ball of `sys` overlaps a tine wall (a wall whose name starts with "tine.") with the walls at
// their pose at sys.time(), and no ball's centre lies inside the shank; otherwise
// "tine.start_x: <what overlaps>". Checks the owned balls only (indices below particles.n_owned): under MPI
// every rank checks its own and the verdicts must be combined (any rank non-empty = a problem).
std::string tine_overlap_problem(const System& sys);

}  // namespace dem
