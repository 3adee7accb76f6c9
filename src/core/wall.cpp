#include "core/wall.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/polygon.hpp"

namespace dem {

Vec3 rotate_about_axis(const Vec3& v, const Vec3& axis, double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return c * v + s * cross(axis, v) + (1.0 - c) * dot(axis, v) * axis;
}

Wall::Wall(const WallSpec& spec) : spec_(spec), deck_friction_(spec.friction) {
  spec_.motion.axis = normalized(spec_.motion.axis);
  spec_.servo.direction = normalized(spec_.servo.direction);
  ref_normal_ = polygon_normal(spec_.vertices);
  set_time(0.0);
}

void Wall::set_time(double t) {
  const WallMotionSpec& m = spec_.motion;
  const double s = std::max(0.0, t - m.start);
  const bool moving = t > m.start;
  const double two_pi = 2.0 * std::numbers::pi;
  const Vec3 u = s * m.velocity + (std::sin(two_pi * m.frequency * s + m.phase) - std::sin(m.phase)) * m.amplitude;
  const double angle = m.angular_rate * s +
                       m.angle_amplitude * (std::sin(two_pi * m.angle_frequency * s + m.angle_phase) - std::sin(m.angle_phase));
  velocity_ = moving ? m.velocity + (two_pi * m.frequency * std::cos(two_pi * m.frequency * s + m.phase)) * m.amplitude : Vec3{};
  // Omega(t) = A w cos(w t) for the tine (eq. 6.2.1)
  const double rate = m.angular_rate + m.angle_amplitude * two_pi * m.angle_frequency *
                                           std::cos(two_pi * m.angle_frequency * s + m.angle_phase);
  omega_ = moving ? rate * m.axis : Vec3{};
  if (spec_.servo.enabled) {
    velocity_ += servo_speed_ * spec_.servo.direction;
    center_ = m.center + u + servo_offset_ * spec_.servo.direction;
  } else {
    center_ = m.center + u;
  }
  vertices_.resize(spec_.vertices.size());
  for (std::size_t k = 0; k < vertices_.size(); ++k)
    vertices_[k] = center_ + rotate_about_axis(spec_.vertices[k] - m.center, m.axis, angle);
  normal_ = rotate_about_axis(ref_normal_, m.axis, angle);
  prepare_edges(vertices_.data(), static_cast<int>(vertices_.size()), normal_, edges_);
}

double Wall::max_displacement_since(const std::vector<Vec3>& vertices_then) const {
  double d2 = 0.0;
  for (std::size_t k = 0; k < vertices_.size(); ++k) d2 = std::max(d2, norm2(vertices_[k] - vertices_then[k]));
  return std::sqrt(d2);
}

}  // namespace dem
