#include "scenarios/tine.hpp"

#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <string_view>

#include <fmt/format.h>

#include "core/polygon.hpp"
#include "core/wall.hpp"

namespace dem {
namespace {

double radians(double deg) { return deg * std::numbers::pi / 180.0; }

WallSpec tine_wall(const TineSpec& t, std::string name, std::vector<Vec3> vertices) {
  WallSpec w;
  w.name = std::move(name);
  w.vertices = std::move(vertices);
  w.kn = t.kn;
  w.ks = t.ks;
  w.friction = t.friction;
  w.friction_rule = t.friction_rule;
  w.rolling_friction = t.rolling_friction;
  WallMotionSpec& m = w.motion;
  m.velocity = {t.speed, 0.0, 0.0};  // 6.2.1: along the bin's centre line in +x
  m.axis = {0.0, 1.0, 0.0};
  m.center = t.pivot;
  if (t.frequency > 0.0) {
    // theta(t) = A sin(w s)  =>  Omega = A w cos(w s)  (eq. 6.2.1)
    m.angle_amplitude = t.angle_amplitude;
    m.angle_frequency = t.frequency;
  }
  m.start = t.start;
  return w;
}

bool starts_with(std::string_view s, std::string_view prefix) { return s.substr(0, prefix.size()) == prefix; }

// The shank as a right prism: four side faces with outward normals and the extent along its axis.
struct Shank {
  std::array<Vec3, 4> point{}, outward{};
  Vec3 axis{};
  double lo = 0.0, hi = 0.0;
  bool valid = false;

  bool contains(const Vec3& p) const {
    if (!valid) return false;
    for (int k = 0; k < 4; ++k)
      if (!(dot(p - point[k], outward[k]) < 0.0)) return false;
    const double h = dot(p, axis);
    return h > lo && h < hi;
  }
};

Shank shank_of(const std::vector<const Wall*>& faces) {
  Shank s;
  if (faces.size() != 4) return s;
  Vec3 centroid{};
  int count = 0;
  for (const Wall* w : faces)
    for (const Vec3& v : w->vertices()) centroid += v, ++count;
  centroid = (1.0 / count) * centroid;
  for (int k = 0; k < 4; ++k) {
    const Wall& w = *faces[static_cast<std::size_t>(k)];
    s.point[k] = w.vertices().front();
    s.outward[k] = dot(centroid - s.point[k], w.normal()) < 0.0 ? w.normal() : -w.normal();
  }
  // Two perpendicular faces' normals span the cross-section; the axis is normal to both.
  for (int k = 1; k < 4 && norm(s.axis) == 0.0; ++k)
    if (const Vec3 c = cross(s.outward[0], s.outward[k]); norm(c) > 0.5) s.axis = normalized(c);
  s.lo = std::numeric_limits<double>::infinity();
  s.hi = -s.lo;
  for (const Wall* w : faces)
    for (const Vec3& v : w->vertices()) s.lo = std::min(s.lo, dot(v, s.axis)), s.hi = std::max(s.hi, dot(v, s.axis));
  s.valid = norm(s.axis) > 0.0;
  return s;
}

}  // namespace

void derive_tine(TineSpec& t) {
  const double rake = radians(t.rake_angle), angle = radians(t.vibrating_angle);
  t.tip = {t.start_x + t.share_length * std::cos(rake), t.y, t.surface_z - t.depth};
  t.pivot = t.tip + Vec3{-t.pivot_height * std::tan(angle), 0.0, t.pivot_height};
  t.pivot_radius = t.pivot_height / std::cos(angle);
  t.angle_amplitude = t.amplitude / t.pivot_radius;
  // The crank end of the connecting rod moves crank_amplitude when the tine turns A: L A = crank_amplitude (E.2.1).
  t.crank_lever = t.amplitude > 0.0 ? t.crank_amplitude * t.pivot_radius / t.amplitude : 0.0;
}

std::vector<WallSpec> tine_walls(const TineSpec& t) {
  const double rake = radians(t.rake_angle);
  const double heel_z = t.tip.z + t.share_length * std::sin(rake);
  const double top_z = t.surface_z + t.shank_height;
  const double xf = t.start_x, xb = t.start_x - t.shank_width;
  const double yl = t.y + 0.5 * t.shank_thickness, yr = t.y - 0.5 * t.shank_thickness;
  const double sl = t.y + 0.5 * t.share_width, sr = t.y - 0.5 * t.share_width;
  std::vector<WallSpec> walls;
  // Vertex orders give outward right-hand normals: front +x, back -x, left +y, right -y, share (s, 0, c).
  walls.push_back(tine_wall(t, "tine.shank.front", {{xf, yr, heel_z}, {xf, yl, heel_z}, {xf, yl, top_z}, {xf, yr, top_z}}));
  walls.push_back(tine_wall(t, "tine.shank.back", {{xb, yr, heel_z}, {xb, yr, top_z}, {xb, yl, top_z}, {xb, yl, heel_z}}));
  walls.push_back(tine_wall(t, "tine.shank.left", {{xb, yl, heel_z}, {xb, yl, top_z}, {xf, yl, top_z}, {xf, yl, heel_z}}));
  walls.push_back(tine_wall(t, "tine.shank.right", {{xb, yr, heel_z}, {xf, yr, heel_z}, {xf, yr, top_z}, {xb, yr, top_z}}));
  walls.push_back(tine_wall(t, "tine.share", {{xf, sr, heel_z}, {t.tip.x, sr, t.tip.z}, {t.tip.x, sl, t.tip.z}, {xf, sl, heel_z}}));
  return walls;
}

std::string tine_overlap_problem(const System& sys) {
  std::vector<Wall> walls;
  for (const Wall& w : sys.walls) {
    if (!starts_with(w.name(), kTineWallPrefix)) continue;
    walls.push_back(w);
    walls.back().set_time(sys.time());
  }
  if (walls.empty()) return {};
  std::vector<const Wall*> faces;
  for (const Wall& w : walls)
    if (starts_with(w.name(), "tine.shank.")) faces.push_back(&w);
  const Shank shank = shank_of(faces);

  const Particles& p = sys.particles;
  std::size_t overlapping = 0;
  std::string first;
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    std::string what;
    if (shank.contains(p.x[i])) what = "lies inside the shank";
    for (std::size_t k = 0; k < walls.size() && what.empty(); ++k) {
      const Wall& w = walls[k];
      const PolygonPoint q = w.nearest_point(p.x[i]);
      if (q.distance < p.radius[i]) what = fmt::format("overlaps wall \"{}\" by {:.4g} m", w.name(), p.radius[i] - q.distance);
    }
    if (what.empty()) continue;
    if (overlapping++ == 0)
      first = fmt::format("ball {} at ({:.4f}, {:.4f}, {:.4f}) m, radius {:.4g} m, {}", p.gid[i], p.x[i].x, p.x[i].y,
                          p.x[i].z, p.radius[i], what);
  }
  if (overlapping == 0) return {};
  return fmt::format("tine.start_x: the tine starts inside the balls at t = {:.6g} s: {} ball(s) overlap it (first: {}); "
                     "start it clear of the bed (outside the bin, or above the settled surface)",
                     sys.time(), overlapping, first);
}

}  // namespace dem
