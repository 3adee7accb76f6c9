#include "deck/polygon.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

namespace dem::deck_detail {
namespace {

// Largest distance between two vertices: the length scale that makes the tolerances unit-free.
double diameter(const std::vector<Vec3>& v) {
  double d = 0.0;
  for (std::size_t i = 0; i < v.size(); ++i)
    for (std::size_t j = i + 1; j < v.size(); ++j) d = std::max(d, norm(v[i] - v[j]));
  return d;
}

Vec3 centroid(const std::vector<Vec3>& v) {
  Vec3 c;
  for (const Vec3& p : v) c += p;
  return (1.0 / static_cast<double>(v.size())) * c;
}

// Newell's normal: twice the vector area. Robust for any planar polygon, convex or not, and taken
// about the centroid to keep round-off small far from the origin.
Vec3 newell_normal(const std::vector<Vec3>& v, const Vec3& c) {
  Vec3 n;
  for (std::size_t i = 0; i < v.size(); ++i) n += cross(v[i] - c, v[(i + 1) % v.size()] - c);
  return n;
}

std::string find_repeated(const std::vector<Vec3>& v, double tol) {
  for (std::size_t i = 0; i < v.size(); ++i)
    for (std::size_t j = i + 1; j < v.size(); ++j)
      if (norm(v[i] - v[j]) <= tol) return fmt::format("vertices {} and {} coincide", i, j);
  return {};
}

std::string find_off_plane(const std::vector<Vec3>& v, const Vec3& c, const Vec3& n, double tol) {
  std::size_t worst = 0;
  double dev = 0.0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const double d = std::abs(dot(v[i] - c, n));
    if (d > dev) dev = d, worst = i;
  }
  if (dev <= tol) return {};
  return fmt::format("not planar: vertex {} is {} m off the mean plane (tolerance {} m)", worst, dev, tol);
}

// With n oriented by the winding (Newell), a convex polygon turns the same way (left about n) at every
// vertex, and a simple one turns through 2 pi in total; a star turns through 4 pi or more.
std::string find_non_convex(const std::vector<Vec3>& v, const Vec3& n, double size) {
  const std::size_t m = v.size();
  double turned = 0.0;
  for (std::size_t i = 0; i < m; ++i) {
    const Vec3 in = v[i] - v[(i + m - 1) % m];
    const Vec3 out = v[(i + 1) % m] - v[i];
    const double s = dot(cross(in, out), n);
    if (s < -kPolygonTolerance * size * size) return fmt::format("not convex: reflex angle at vertex {}", i);
    turned += std::atan2(std::max(s, 0.0), dot(in, out));
  }
  if (turned > 3.0 * std::numbers::pi)
    return "not a simple polygon: its edges cross (list the vertices in order around the boundary)";
  return {};
}

}  // namespace

std::string check_wall_polygon(const std::vector<Vec3>& v) {
  if (v.size() < 3) return fmt::format("a wall needs at least 3 vertices (got {})", v.size());
  const double size = diameter(v);
  const double tol = kPolygonTolerance * size;
  if (std::string why = find_repeated(v, tol); !why.empty()) return why;
  const Vec3 c = centroid(v);
  const Vec3 area2 = newell_normal(v, c);
  if (norm(area2) <= kPolygonTolerance * size * size)
    return "the vertices enclose no area (collinear, or edges that cross)";
  const Vec3 n = normalized(area2);
  if (std::string why = find_off_plane(v, c, n, tol); !why.empty()) return why;
  return find_non_convex(v, n, size);
}

}  // namespace dem::deck_detail
