// Balls against polygon walls: static equilibrium on a floor, rolling and sliding down an incline, the
// contact normal at a face, an edge and a vertex, and the contact velocity of a moving, rotating wall.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <random>

#include "core/polygon.hpp"
#include "physics_test_util.hpp"

using namespace dem_test;
using dem::Vec3;

TEST_CASE("Ball resting on a floor: overlap = m g / K with K the series stiffness of ball and wall", "[walls][static]") {
  const double R = 0.01, kb = 1e5, kw = 2e5;
  dem::SimulationSpec s = basic_spec(kb, kb, 0.5);
  s.gravity = {0, 0, -9.81};
  s.damping.local = 0.7;
  s.walls.push_back(rectangle_wall("floor", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0.1, 0.1, kw, kw, 0.5));
  dem::System sys(s);
  const auto a = sys.particles.add(0, {0.01, -0.02, R}, R, 2000, 0);
  // A second ball on top: the upper contact carries m g, the floor 2 m g.
  const auto b = sys.particles.add(1, {0.01, -0.02, 3 * R}, R, 2000, 0);
  sys.invalidate_neighbors();
  sys.set_dt(0.1 * sys.critical_time_step());
  sys.run_steps(20000);
  const double m = sys.particles.mass[a], g = 9.81;
  const double K_wall = dem::in_series(kb, kw), K_ball = dem::in_series(kb, kb);
  const double U_floor = R - sys.particles.x[a].z;
  const double U_pair = 2 * R - (sys.particles.x[b].z - sys.particles.x[a].z);
  std::printf("floor overlap %.6e (2 m g / K = %.6e), ball-ball overlap %.6e (m g / K = %.6e)\n", U_floor,
              2 * m * g / K_wall, U_pair, m * g / K_ball);
  CHECK(rel_err(U_floor, 2 * m * g / K_wall) < 1e-3);
  CHECK(rel_err(U_pair, m * g / K_ball) < 1e-3);
  CHECK(rel_err(-sys.wall_load(0).force.z, 2 * m * g) < 1e-3);
  CHECK(std::abs(sys.wall_load(0).force.x) < 1e-6 * m * g);
  CHECK(std::abs(sys.particles.x[b].x - 0.01) < 1e-9);  // the stack stays upright
}

TEST_CASE("Ball on an incline, spin free: rolls at 5/7 g sin(theta) while tan(theta) <= 7/2 mu, else slips", "[walls][incline]") {
  const double g = 9.81, mu = 0.3;
  for (double deg : {15.0, 40.0, 55.0, 70.0}) {
    const double th = deg * kPi / 180.0;
    const bool rolls = std::tan(th) <= 3.5 * mu;
    const double want = rolls ? 5.0 / 7.0 * g * std::sin(th) : g * (std::sin(th) - mu * std::cos(th));
    const InclineResult r = incline(deg, false);
    std::printf("incline %.0f deg, spin free: a = %.5f, expected %.5f (%s), slip/speed %.2e\n", deg, r.accel, want,
                rolls ? "rolling" : "slipping", r.slip_ratio);
    CHECK(rel_err(r.accel, want) < 0.01);
    if (rolls) CHECK(r.slip_ratio < 1e-2);
    else CHECK(r.slip_ratio > 0.1);
  }
}

TEST_CASE("Ball on an incline, spin fixed: stays while tan(theta) < mu, slides at g (sin - mu cos) otherwise", "[walls][incline]") {
  const double g = 9.81, mu = 0.3;
  for (double deg : {10.0, 15.0, 30.0, 45.0}) {
    const double th = deg * kPi / 180.0;
    const InclineResult r = incline(deg, true);
    if (std::tan(th) < mu) {
      std::printf("incline %.0f deg, spin fixed: a = %.3e, moved %.3e m (stuck)\n", deg, r.accel, r.travelled);
      CHECK(std::abs(r.accel) < 1e-3 * g * std::sin(th));
      CHECK(r.travelled < 1e-6);
    } else {
      const double want = g * (std::sin(th) - mu * std::cos(th));
      std::printf("incline %.0f deg, spin fixed: a = %.5f, expected %.5f (sliding)\n", deg, r.accel, want);
      CHECK(rel_err(r.accel, want) < 0.01);
    }
  }
}

TEST_CASE("Ball-polygon contact: force along the face, edge and vertex normals", "[walls][polygon]") {
  const double R = 0.01, U = 1e-4, kb = 1e5, kw = 3e5;
  const double K = dem::in_series(kb, kw);
  struct Case {
    const char* name;
    Vec3 nearest;  // point of the square [0, 0.1]^2 x {0} nearest to the ball
    Vec3 dir;      // from that point to the ball centre
  };
  const Case cases[] = {
      {"face", {0.05, 0.04, 0}, {0, 0, 1}},
      {"face from below", {0.05, 0.04, 0}, {0, 0, -1}},
      {"edge", {0, 0.05, 0}, dem::normalized({-std::sin(0.7), 0, std::cos(0.7)})},
      {"edge (far side)", {0.03, 0.1, 0}, dem::normalized({0, 1.0, -0.4})},
      {"vertex", {0, 0, 0}, dem::normalized({-1.0, -1.5, 1.0})},
      {"vertex (opposite)", {0.1, 0.1, 0}, dem::normalized({0.2, 1.0, -0.3})},
  };
  for (bool reversed : {false, true}) {
    for (const Case& c : cases) {
      dem::SimulationSpec s = basic_spec(kb, kb, 0.5);
      dem::WallSpec w = rectangle_wall("sq", {0.05, 0.05, 0}, {1, 0, 0}, {0, 1, 0}, 0.05, 0.05, kw, kw, 0.5);
      if (reversed) std::swap(w.vertices[1], w.vertices[3]);  // opposite orientation: same contacts
      s.walls.push_back(w);
      dem::System sys(s);
      const Vec3 x = c.nearest + (R - U) * c.dir;
      const auto a = sys.particles.add(0, x, R, 2000, 0);
      sys.invalidate_neighbors();
      sys.set_dt(1e-5);
      sys.compute_forces();
      const Vec3 want = K * U * c.dir;  // on the ball, pushing it away from the wall along the normal
      const Vec3 got = sys.particles.force[a];
      INFO(c.name << (reversed ? " (reversed polygon)" : ""));
      CHECK(dem::norm(got - want) < 1e-9 * dem::norm(want));
      const Vec3 xc = x + (R - 0.5 * U) * (-1.0 * c.dir);  // (A.3.4)
      const dem::WallLoad load = sys.wall_load(0);
      CHECK(dem::norm(load.force + want) < 1e-8 * dem::norm(want));
      CHECK(dem::norm(load.moment_origin - dem::cross(xc, -1.0 * want)) < 1e-8 * dem::norm(want) * 0.1);
      CHECK(dem::norm(sys.particles.moment[a]) < 1e-12 * dem::norm(want) * R);  // normal force: no moment
    }
  }
}

TEST_CASE("Moving, rotating wall: contact velocity is v + omega x (x_c - centre of rotation)", "[walls][motion]") {
  const double R = 0.01, U = 1e-4, kb = 1e5, kw = 1e5, dt = 1e-5;
  const double ks = dem::in_series(kb, kw);
  for (double rate : {2.0, -5.0}) {
    dem::SimulationSpec s = basic_spec(kb, kb, 10.0);  // no slip
    dem::WallSpec w = rectangle_wall("sq", {0.05, 0.05, 0}, {1, 0, 0}, {0, 1, 0}, 0.05, 0.05, kw, kw, 10.0);
    w.motion.axis = {1, 2, 3};
    w.motion.center = {0.3, -0.2, 0.1};
    w.motion.angular_rate = rate;
    w.motion.velocity = {0.05, -0.02, 0.01};
    s.walls.push_back(w);
    dem::System sys(s);
    const auto a = sys.particles.add(0, {0.05, 0.04, R - U}, R, 2000, 0);
    sys.invalidate_neighbors();
    sys.set_dt(dt);
    sys.set_time(1e-7);  // the motion starts at t = 0; a moment later the wall moves (and has hardly moved)
    sys.compute_forces();
    const dem::Wall& wall = sys.walls[0];
    REQUIRE(dem::norm(wall.omega()) == Approx(std::abs(rate)));
    // Expected, from the wall's pose at t: contact point, normal and the wall's material velocity there.
    const Vec3 xb = sys.particles.x[a];
    const dem::PolygonPoint q = dem::nearest_point(wall.vertices().data(), 4, wall.normal(), xb);
    const Vec3 n = dem::normalized(q.point - xb);
    const double Ut = R - q.distance;
    const Vec3 xc = xb + (R - 0.5 * Ut) * n;
    const Vec3 c = w.motion.center + 1e-7 * w.motion.velocity;  // the centre moves with the translation
    const Vec3 V = w.motion.velocity + dem::cross(rate * dem::normalized(w.motion.axis), xc - c);
    const Vec3 Vs = V - dem::dot(V, n) * n;
    const Vec3 want = -ks * dt * Vs;  // (A.3.13-A.3.15): shear force on the wall after the first step
    REQUIRE(sys.wall_pairs().size() == 1);
    const Vec3 got = sys.wall_pairs().state[0].shear_force;
    std::printf("rotating wall (rate %+.1f): shear increment %.6e %.6e %.6e, expected %.6e %.6e %.6e\n", rate, got.x,
                got.y, got.z, want.x, want.y, want.z);
    CHECK(dem::norm(got - want) < 1e-9 * dem::norm(want));
    // The same with the centre taken at the origin would be far off: the test can tell them apart.
    const Vec3 V0 = w.motion.velocity + dem::cross(rate * dem::normalized(w.motion.axis), xc);
    CHECK(dem::norm(-ks * dt * (V0 - dem::dot(V0, n) * n) - want) > 0.1 * dem::norm(want));
    // The ball feels the opposite force: its tangential part is -F^s.
    const Vec3 fb = sys.particles.force[a];
    CHECK(dem::norm((fb - dem::dot(fb, n) * n) + got) < 1e-9 * dem::norm(want));
  }
}

TEST_CASE("A moving wall's nearest points use the edges of its present pose", "[walls][motion][polygon]") {
  // Wall::nearest_point() reads the edges prepared when the wall moved (Wall::set_time); they must be those of the
  // vertices at that time, so it gives the bits of nearest_point() on the present vertices, face, edge and vertex.
  dem::WallSpec w = rectangle_wall("sq", {0.05, 0.05, 0}, {1, 0, 0}, {0, 1, 0}, 0.05, 0.03, 1e5, 1e5, 0.5);
  w.vertices.insert(w.vertices.begin() + 2, Vec3{0.12, 0.05, 0.0});  // a pentagon: one edge no rectangle has
  w.motion.axis = {1, 2, 3};
  w.motion.center = {0.3, -0.2, 0.1};
  w.motion.angular_rate = 3.0;
  w.motion.velocity = {0.5, -0.2, 0.1};
  dem::Wall wall(w);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-0.15, 0.25);
  int face = 0, edge = 0, vertex = 0;
  for (double t : {0.0, 0.1, 0.37, 1.2}) {
    wall.set_time(t);
    const std::vector<Vec3>& v = wall.vertices();
    for (int i = 0; i < 200; ++i) {
      const Vec3 p = v[0] + Vec3{u(rng), u(rng), u(rng)};
      const dem::PolygonPoint got = wall.nearest_point(p);
      const dem::PolygonPoint want = dem::nearest_point(v.data(), static_cast<int>(v.size()), wall.normal(), p);
      CHECK(got.point.x == want.point.x);
      CHECK(got.point.y == want.point.y);
      CHECK(got.point.z == want.point.z);
      CHECK(got.distance == want.distance);
      CHECK(got.feature == want.feature);
      CHECK(got.index == want.index);
      face += want.feature == dem::PolygonFeature::Face;
      edge += want.feature == dem::PolygonFeature::Edge;
      vertex += want.feature == dem::PolygonFeature::Vertex;
    }
  }
  std::printf("moving pentagon: %d face, %d edge, %d vertex points\n", face, edge, vertex);
  CHECK(face > 0);
  CHECK(edge > 0);
  CHECK(vertex > 0);
}
