#pragma once
// A kinematic wall: a planar convex polygon moved by a prescribed translation and rotation (spec.hpp).
// The pose is evaluated in closed form from the time, so it never drifts and a restart needs only the time.
#include <string>
#include <vector>

#include "core/polygon.hpp"
#include "core/spec.hpp"
#include "core/vec3.hpp"

namespace dem {

class Wall {
 public:
  explicit Wall(const WallSpec& spec);

  // Moves the wall to its pose at time t and sets its velocities at t (prescribed motion plus servo offset).
  void set_time(double t);
  // Servo state: displacement along the servo direction so far, and the present servo speed.
  double servo_offset() const { return servo_offset_; }
  double servo_speed() const { return servo_speed_; }
  void set_servo_state(double offset, double speed) { servo_offset_ = offset; servo_speed_ = speed; }
  // The integral term s of a PI servo ([wall.servo] integral_time), a speed (m/s); 0 for a proportional one.
  double servo_integral() const { return servo_integral_; }
  void set_servo_integral(double s) { servo_integral_ = s; }
  // A wall switched off (a stage's walls_off: the released lid) touches no ball; its pose still follows time.
  bool enabled() const { return enabled_; }
  void set_enabled(bool on) { enabled_ = on; }

  // Velocity of the wall's material point at p: translation plus omega x (p - centre of rotation).
  Vec3 velocity_at(const Vec3& p) const { return velocity_ + cross(omega_, p - center_); }
  // Largest distance any point of the wall has moved from where it was at time t0 (attained at a vertex).
  double max_displacement_since(const std::vector<Vec3>& vertices_then) const;

  const std::string& name() const { return spec_.name; }
  const std::vector<Vec3>& vertices() const { return vertices_; }
  const Vec3& normal() const { return normal_; }
  // The nearest point of the wall to p (polygon.hpp).
  PolygonPoint nearest_point(const Vec3& p) const {
    return dem::nearest_point(vertices_.data(), static_cast<int>(vertices_.size()), normal_, edges_, p);
  }
  const Vec3& omega() const { return omega_; }
  const Vec3& center() const { return center_; }
  const Vec3& velocity() const { return velocity_; }
  double kn() const { return spec_.kn; }
  double ks() const { return spec_.ks; }
  double friction() const { return spec_.friction; }
  const std::optional<double>& rolling_friction() const { return spec_.rolling_friction; }
  const WallSpec& spec() const { return spec_; }
  // A stage's friction coefficient for this wall ([[stage.wall_friction]]); nullopt: the deck's own.
  void set_stage_friction(std::optional<double> mu) { spec_.friction = mu ? *mu : deck_friction_; }

 private:
  WallSpec spec_;
  Vec3 ref_normal_;
  std::vector<Vec3> vertices_;
  Vec3 normal_, velocity_, omega_, center_;
  PolygonEdges edges_;
  double servo_offset_ = 0.0, servo_speed_ = 0.0, servo_integral_ = 0.0;
  bool enabled_ = true;
  double deck_friction_;
};

// Rotation of v by `angle` about the unit vector `axis` (Rodrigues).
Vec3 rotate_about_axis(const Vec3& v, const Vec3& axis, double angle);

}  // namespace dem
