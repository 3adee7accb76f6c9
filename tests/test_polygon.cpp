// Polygon wall geometry: closed-form face/edge/vertex cases, a brute-force check on random convex polygons,
// and validation of wall polygons.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "core/polygon.hpp"

using dem::PolygonFeature;
using dem::PolygonPoint;
using dem::Vec3;

namespace {

constexpr double kPi = 3.14159265358979323846;

// An orthonormal frame (u, w, n) at origin t: local (a, b, c) -> t + a u + b w + c n, so the local
// xy-plane becomes a tilted plane with normal n.
struct Frame {
  Vec3 t, u, w, n;
  Vec3 operator()(double a, double b, double c = 0.0) const { return t + a * u + b * w + c * n; }
};

// Rotation of the standard axes about `axis` by `angle` (Rodrigues), then a translation.
Frame make_frame(Vec3 axis, double angle, Vec3 t) {
  axis = dem::normalized(axis);
  auto rot = [&](const Vec3& v) {
    return std::cos(angle) * v + std::sin(angle) * dem::cross(axis, v) +
           ((1.0 - std::cos(angle)) * dem::dot(axis, v)) * axis;
  };
  return {t, rot({1, 0, 0}), rot({0, 1, 0}), rot({0, 0, 1})};
}

const std::vector<Frame>& frames() {
  static const std::vector<Frame> f{
      make_frame({0, 0, 1}, 0.0, {0, 0, 0}),
      make_frame({1, 2, 3}, 0.7, {1e3, -2e3, 5e2}),
      make_frame({1, 0, 0}, kPi / 2, {0.25, 0.5, -3.0}),  // a vertical wall
      make_frame({-2, 1, 0.5}, 2.9, {-40.0, 7.0, 13.0}),  // nearly upside down
  };
  return f;
}

double dist(const Vec3& a, const Vec3& b) { return dem::norm(a - b); }

struct Expect {
  double a, b, c;      // query point, local
  double pa, pb;       // expected nearest point, local (in plane)
  PolygonFeature feature;
  int index;
  double distance;
};

void check_cases(const std::vector<Vec3>& local, const std::vector<Expect>& cases) {
  for (std::size_t fi = 0; fi < frames().size(); ++fi) {
    const Frame& F = frames()[fi];
    std::vector<Vec3> v;
    for (const Vec3& p : local) v.push_back(F(p.x, p.y));
    REQUIRE(dem::check_planar_convex(v).empty());
    const Vec3 nrm = dem::polygon_normal(v);
    CHECK(dist(nrm, F.n) < 1e-12);
    for (const Expect& e : cases) {
      INFO("frame " << fi << " query (" << e.a << ", " << e.b << ", " << e.c << ")");
      const Vec3 p = F(e.a, e.b, e.c);
      // The normal's orientation must not matter.
      for (const Vec3& n : {nrm, -nrm}) {
        const PolygonPoint r = dem::nearest_point(v.data(), int(v.size()), n, p);
        CHECK(r.feature == e.feature);
        CHECK(r.index == e.index);
        CHECK(dist(r.point, F(e.pa, e.pb)) < 1e-9);
        CHECK(r.distance == Approx(e.distance).epsilon(1e-11).margin(1e-11));
      }
    }
  }
}

// Closest point on triangle abc (Ericson, Real-Time Collision Detection, 5.1.5): an independent reference.
Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  using dem::dot;
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Vec3 cp = p - c;
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + (vb * denom) * ab + (vc * denom) * ac;
}

}  // namespace

TEST_CASE("nearest_point: square, closed form", "[polygon]") {
  // Side 2 about the local origin, counter-clockwise about +n. Edges: 0 bottom, 1 right, 2 top, 3 left.
  const std::vector<Vec3> sq{{-1, -1, 0}, {1, -1, 0}, {1, 1, 0}, {-1, 1, 0}};
  check_cases(sq, {
      {0.3, -0.5, 0.7, 0.3, -0.5, PolygonFeature::Face, -1, 0.7},
      {0.3, -0.5, -0.4, 0.3, -0.5, PolygonFeature::Face, -1, 0.4},
      {0.0, 0.0, 0.0, 0.0, 0.0, PolygonFeature::Face, -1, 0.0},
      {1.5, 0.2, 0.7, 1.0, 0.2, PolygonFeature::Edge, 1, std::sqrt(0.25 + 0.49)},
      {-0.4, 1.3, -0.2, -0.4, 1.0, PolygonFeature::Edge, 2, std::sqrt(0.09 + 0.04)},
      {0.9, -4.0, 0.0, 0.9, -1.0, PolygonFeature::Edge, 0, 3.0},
      {-2.0, -0.99, 1.0, -1.0, -0.99, PolygonFeature::Edge, 3, std::sqrt(2.0)},
      {1.5, 1.7, 0.7, 1.0, 1.0, PolygonFeature::Vertex, 2, std::sqrt(0.25 + 0.49 + 0.49)},
      {-3.0, -2.0, 0.0, -1.0, -1.0, PolygonFeature::Vertex, 0, std::sqrt(5.0)},
      {1.2, -1.2, -0.3, 1.0, -1.0, PolygonFeature::Vertex, 1, std::sqrt(0.08 + 0.09)},
      {-1.0001, 1.0001, 0.0, -1.0, 1.0, PolygonFeature::Vertex, 3, std::sqrt(2e-8)},
  });
  // Exactly over the boundary counts as Face. Only in the untilted frame, where the arithmetic is exact
  // (tilted, rounding decides which side of the boundary the projection lands on, and both answers are right).
  for (const Vec3& p : {Vec3{1.0, 0.5, 0.2}, Vec3{1.0, -1.0, -0.2}}) {
    const PolygonPoint r = dem::nearest_point(sq.data(), 4, {0, 0, 1}, p);
    CHECK(r.feature == PolygonFeature::Face);
    CHECK(r.distance == 0.2);
    CHECK(dist(r.point, {p.x, p.y, 0.0}) == 0.0);
  }
}

TEST_CASE("nearest_point: right triangle, closed form", "[polygon]") {
  // (0,0), (4,0), (0,3). Edges: 0 bottom, 1 hypotenuse 3x + 4y = 12, 2 left side.
  const std::vector<Vec3> tri{{0, 0, 0}, {4, 0, 0}, {0, 3, 0}};
  // (4, 3) is 2.4 outside the hypotenuse; its foot (4, 3) - 2.4 (0.6, 0.8) = (2.56, 1.08) lies inside it.
  check_cases(tri, {
      {1.0, 1.0, 0.5, 1.0, 1.0, PolygonFeature::Face, -1, 0.5},
      {2.0, -1.0, 0.3, 2.0, 0.0, PolygonFeature::Edge, 0, std::sqrt(1.09)},
      {4.0, 3.0, -1.0, 2.56, 1.08, PolygonFeature::Edge, 1, std::sqrt(2.4 * 2.4 + 1.0)},
      {-1.0, 1.5, 2.0, 0.0, 1.5, PolygonFeature::Edge, 2, std::sqrt(5.0)},
      {5.0, -1.0, 0.5, 4.0, 0.0, PolygonFeature::Vertex, 1, std::sqrt(2.25)},
      // (-0.5, 1) from (0, 3) is 1.25 (0.6, 0.8) + 1.25 (-1, 0): inside the vertex's normal cone.
      {-0.5, 4.0, 0.0, 0.0, 3.0, PolygonFeature::Vertex, 2, std::sqrt(1.25)},
      {-1.0, -2.0, 0.1, 0.0, 0.0, PolygonFeature::Vertex, 0, std::sqrt(5.01)},
      // Just inside the hypotenuse's region, close to vertex (4, 0): t = 0.98 / 5 along the edge.
      {4.0 - 0.8 * 0.98 + 0.6 * 0.5, 0.6 * 0.98 + 0.8 * 0.5, 0.0, 4.0 - 0.8 * 0.98, 0.6 * 0.98,
       PolygonFeature::Edge, 1, 0.5},
  });
}

TEST_CASE("nearest_point: random convex polygons against brute force", "[polygon]") {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> g(0.0, 1.0);
  int counts[3] = {0, 0, 0};
  for (int poly = 0; poly < 300; ++poly) {
    // Vertices on an ellipse are in convex position; sorted angles with a minimum gap keep them distinct.
    const int n = 3 + int(u(rng) * 10.0);
    std::vector<double> ang;
    for (;;) {
      ang.clear();
      for (int k = 0; k < n; ++k) ang.push_back(2.0 * kPi * u(rng));
      std::sort(ang.begin(), ang.end());
      bool ok = 2.0 * kPi - ang.back() + ang.front() > 0.05;
      for (int k = 1; k < n; ++k) ok = ok && ang[k] - ang[k - 1] > 0.05;
      if (ok) break;
    }
    const double R = std::pow(10.0, -2.0 + 3.0 * u(rng));  // 0.01 .. 10
    const double ea = R, eb = R * (0.1 + 0.9 * u(rng));
    const Frame F = make_frame({g(rng), g(rng), g(rng)}, 2.0 * kPi * u(rng),
                               {100.0 * g(rng) * R, 100.0 * g(rng) * R, 100.0 * g(rng) * R});
    std::vector<Vec3> v;
    for (double a : ang) v.push_back(F(ea * std::cos(a), eb * std::sin(a)));
    const bool clockwise = u(rng) < 0.5;
    if (clockwise) std::reverse(v.begin(), v.end());
    INFO("polygon " << poly << " n=" << n << " R=" << R);
    REQUIRE(dem::check_planar_convex(v).empty());
    const Vec3 nrm = dem::polygon_normal(v);
    REQUIRE(std::abs(std::abs(dem::dot(nrm, F.n)) - 1.0) < 1e-12);

    for (int q = 0; q < 40; ++q) {
      const double c = u(rng) < 0.2 ? 0.0 : R * (2.0 * u(rng) - 1.0);
      const Vec3 p = F(2.0 * R * (2.0 * u(rng) - 1.0), 2.0 * R * (2.0 * u(rng) - 1.0), c);
      const PolygonPoint r = dem::nearest_point(v.data(), n, nrm, p);
      INFO("query " << q);
      ++counts[int(r.feature)];
      CHECK(r.distance == Approx(dist(p, r.point)).epsilon(1e-12).margin(1e-12 * R));

      // Exact reference: the nearest of the nearest points of the fan triangles.
      Vec3 ref = v[0];
      double dref = dist(p, ref);
      for (int k = 1; k + 1 < n; ++k) {
        const Vec3 cp = closest_on_triangle(p, v[0], v[k], v[k + 1]);
        if (dist(p, cp) < dref) { dref = dist(p, cp); ref = cp; }
      }
      CHECK(r.distance == Approx(dref).epsilon(1e-12).margin(1e-11 * R));
      CHECK(dist(r.point, ref) < 1e-6 * R);  // distance^2 is strongly convex, so the point is close too

      // The feature matches the point: Face -> p - point along the normal; Edge k -> inside segment k with
      // p - point perpendicular to it; Vertex k -> the vertex itself.
      const double tol = 1e-9 * R;
      switch (r.feature) {
        case PolygonFeature::Face:
          CHECK(r.index == -1);
          CHECK(dem::norm(dem::cross(p - r.point, nrm)) < tol);
          break;
        case PolygonFeature::Edge: {
          REQUIRE((r.index >= 0 && r.index < n));
          const Vec3 a = v[r.index], e = v[(r.index + 1) % n] - a;
          const double t = dem::dot(r.point - a, e) / dem::dot(e, e);
          CHECK((t > 0.0 && t < 1.0));
          CHECK(dem::norm(dem::cross(r.point - a, e)) / dem::norm(e) < tol);
          CHECK(std::abs(dem::dot(p - r.point, e)) / dem::norm(e) < tol);
          break;
        }
        case PolygonFeature::Vertex:
          REQUIRE((r.index >= 0 && r.index < n));
          CHECK(dist(r.point, v[r.index]) == 0.0);
          break;
      }

      // Dense sampling of the polygon: no sample is nearer, and the nearest sample is within the spacing.
      if (q < 5) {
        const int m = 60;
        double dmin = 1e300, spacing = 0.0;
        for (int k = 1; k + 1 < n; ++k) {
          const Vec3 a = v[0], ab = v[k] - a, ac = v[k + 1] - a;
          spacing = std::max(spacing, std::max(dem::norm(ab), dem::norm(ac)) / m);
          for (int i = 0; i <= m; ++i)
            for (int j = 0; i + j <= m; ++j)
              dmin = std::min(dmin, dist(p, a + (double(i) / m) * ab + (double(j) / m) * ac));
        }
        CHECK(r.distance <= dmin + 1e-12 * R);
        CHECK(dmin - r.distance <= 2.0 * spacing);
      }
    }
  }
  // The query box reaches all three kinds of feature.
  CHECK(counts[0] > 500);
  CHECK(counts[1] > 500);
  CHECK(counts[2] > 500);
}

TEST_CASE("check_planar_convex and polygon_normal", "[polygon]") {
  using Catch::Contains;
  const Frame F = frames()[1];
  auto tilt = [&](std::vector<Vec3> local) {
    for (Vec3& p : local) p = F(p.x, p.y, p.z);
    return local;
  };
  std::vector<Vec3> hex;
  for (int k = 0; k < 6; ++k) hex.push_back({std::cos(k * kPi / 3), std::sin(k * kPi / 3), 0.0});
  CHECK(dem::check_planar_convex(tilt(hex)) == "");
  CHECK(dist(dem::polygon_normal(tilt(hex)), F.n) < 1e-12);
  std::vector<Vec3> rev = tilt(hex);
  std::reverse(rev.begin(), rev.end());
  CHECK(dem::check_planar_convex(rev) == "");  // clockwise is fine: the normal just flips
  CHECK(dist(dem::polygon_normal(rev), -F.n) < 1e-12);
  // A collinear middle vertex keeps the polygon convex.
  CHECK(dem::check_planar_convex(tilt({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {2, 1, 0}, {0, 1, 0}})) == "");

  CHECK_THAT(dem::check_planar_convex({{0, 0, 0}, {1, 0, 0}}), Contains("fewer than 3"));
  CHECK_THAT(dem::check_planar_convex({}), Contains("fewer than 3"));
  CHECK_THAT(dem::check_planar_convex(tilt({{0, 0, 0}, {1, 0, 0}, {1, 1, 0.1}, {0, 1, 0}})),
             Contains("not planar"));
  // Dart (arrowhead): the vertex (1, 0.5) is reflex.
  CHECK_THAT(dem::check_planar_convex(tilt({{0, 0, 0}, {1, 2, 0}, {2, 0, 0}, {1, 0.5, 0}})),
             Contains("not convex"));
  // Pentagram: every corner turns the same way, yet it is not convex.
  std::vector<Vec3> star;
  for (int k = 0; k < 5; ++k) star.push_back({std::cos(k * 4 * kPi / 5), std::sin(k * 4 * kPi / 5), 0.0});
  CHECK_THAT(dem::check_planar_convex(tilt(star)), Contains("not convex"));
  CHECK_THAT(dem::check_planar_convex(tilt({{0, 0, 0}, {1, 0, 0}, {1, 0, 0}, {0, 1, 0}})), Contains("repeated"));
  CHECK_THAT(dem::check_planar_convex(tilt({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 0, 0}, {0, 1, 0}})),
             Contains("repeated"));
  CHECK_THAT(dem::check_planar_convex({{1, 1, 1}, {1, 1, 1}, {1, 1, 1}}), Contains("repeated"));
  CHECK_THAT(dem::check_planar_convex(tilt({{0, 0, 0}, {1, 0, 0}, {3, 0, 0}})), Contains("zero area"));
  CHECK_THAT(dem::check_planar_convex({{0, 0, 0}, {1, 0, 0}, {NAN, 1, 0}}), Contains("not finite"));
  CHECK(dem::polygon_normal({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}).x == 0.0);  // no area, no normal
}
