#pragma once
// Internal to the deck reader: the geometric checks on a wall polygon.
#include <string>
#include <vector>

#include "core/vec3.hpp"

namespace dem::deck_detail {

// Relative tolerance of the polygon checks: distances are compared with this times the polygon's size.
inline constexpr double kPolygonTolerance = 1e-9;

// Empty when `v` is a wall the engine can use: at least 3 distinct vertices, planar, convex and simple,
// listed in order around the boundary (either sense). Otherwise the reason, in words.
std::string check_wall_polygon(const std::vector<Vec3>& v);

}  // namespace dem::deck_detail
