#include "core/polygon.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dem {

void prepare_edges(const Vec3* v, int n, const Vec3& normal, PolygonEdges& e) {
  e.edge.resize(static_cast<std::size_t>(n));
  e.side.resize(static_cast<std::size_t>(n));
  e.length2.resize(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    const std::size_t i = static_cast<std::size_t>(k);
    e.edge[i] = v[k + 1 == n ? 0 : k + 1] - v[k];
    e.side[i] = cross(normal, e.edge[i]);
    e.length2[i] = dot(e.edge[i], e.edge[i]);
  }
}

PolygonPoint nearest_point(const Vec3* v, int n, const Vec3& normal, const PolygonEdges& e, const Vec3& p) {
  const double d = dot(p - v[0], normal);  // signed distance to the plane
  const Vec3 q = p - d * normal;           // projection onto the plane

  // Inside test: s_k = (n x e_k) . (p - v_k) is twice the signed area of (v_k, v_k+1, q). Inside a convex
  // polygon all s_k share one sign; outside some have each sign (they sum to twice the area, so they cannot
  // all be <= 0 either). Testing "mixed signs" makes the result independent of the normal's orientation,
  // and the loop stops at the first proof that q is outside.
  bool neg = false, pos = false;
  for (int k = 0; k < n; ++k) {
    const double s = dot(e.side[static_cast<std::size_t>(k)], p - v[k]);
    neg = neg || s < 0.0;
    pos = pos || s > 0.0;
    if (neg && pos) break;
  }
  if (!(neg && pos)) return {q, PolygonFeature::Face, -1, std::abs(d)};

  // Outside: the nearest point is on the boundary. Scan every edge (n is small, and a full scan needs no
  // reasoning about which edges are visible, so it stays right under rounding), clamping to the segment.
  // Distances are compared in the plane: the out-of-plane part d^2 is common to all and would only blur them.
  double best = std::numeric_limits<double>::infinity();
  PolygonPoint r{v[0], PolygonFeature::Vertex, 0, 0.0};
  for (int k = 0; k < n; ++k) {
    const int k1 = k + 1 == n ? 0 : k + 1;
    const Vec3& a = v[k];
    const Vec3& ek = e.edge[static_cast<std::size_t>(k)];
    const double ee = e.length2[static_cast<std::size_t>(k)];
    const double t = ee > 0.0 ? dot(q - a, ek) / ee : 0.0;  // a zero-length edge degenerates to its vertex
    Vec3 c;
    PolygonFeature f;
    int idx;
    if (t <= 0.0) {
      c = a; f = PolygonFeature::Vertex; idx = k;
    } else if (t >= 1.0) {
      c = v[k1]; f = PolygonFeature::Vertex; idx = k1;
    } else {
      c = a + t * ek; f = PolygonFeature::Edge; idx = k;
    }
    const double dist2 = norm2(q - c);
    if (dist2 < best) {
      best = dist2;
      r.point = c; r.feature = f; r.index = idx;
    }
  }
  r.distance = norm(p - r.point);
  return r;
}

PolygonPoint nearest_point(const Vec3* v, int n, const Vec3& normal, const Vec3& p) {
  PolygonEdges e;
  prepare_edges(v, n, normal, e);
  return nearest_point(v, n, normal, e, p);
}

namespace {

// Twice the vector area. Newell's sum of v_i x v_i+1 is translation invariant; taking v[0] as origin
// (the fan form of the same sum) avoids cancellation when the polygon lies far from the coordinate origin.
Vec3 vector_area2(const std::vector<Vec3>& v) {
  Vec3 s{};
  if (v.size() < 3) return s;
  const Vec3 o = v[0];
  for (std::size_t i = 1; i + 1 < v.size(); ++i) s += cross(v[i] - o, v[i + 1] - o);
  return s;
}

}  // namespace

Vec3 polygon_normal(const std::vector<Vec3>& v) { return normalized(vector_area2(v)); }

std::string check_planar_convex(const std::vector<Vec3>& v, double rel_tol) {
  const std::size_t n = v.size();
  if (n < 3) return "fewer than 3 vertices (" + std::to_string(n) + ")";
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i].x) || !std::isfinite(v[i].y) || !std::isfinite(v[i].z))
      return "vertex " + std::to_string(i) + " is not finite";

  Vec3 lo = v[0], hi = v[0];
  for (const Vec3& p : v) {
    lo.x = std::min(lo.x, p.x); lo.y = std::min(lo.y, p.y); lo.z = std::min(lo.z, p.z);
    hi.x = std::max(hi.x, p.x); hi.y = std::max(hi.y, p.y); hi.z = std::max(hi.z, p.z);
  }
  const double size = norm(hi - lo);
  const double tol = rel_tol * size;
  // All pairs, not just neighbours: a vertex visited twice makes the boundary touch itself.
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      if (!(norm(v[i] - v[j]) > tol))
        return "repeated vertex (" + std::to_string(i) + " and " + std::to_string(j) + ")";

  const Vec3 a2 = vector_area2(v);
  if (!(0.5 * norm(a2) > rel_tol * size * size)) return "zero area";
  const Vec3 nrm = normalized(a2);

  Vec3 c{};
  for (const Vec3& p : v) c += p;
  c *= 1.0 / double(n);
  for (std::size_t i = 0; i < n; ++i)
    if (std::abs(dot(v[i] - c, nrm)) > tol)
      return "not planar (vertex " + std::to_string(i) + " is off the plane)";

  // Convex iff every vertex is on the inner side of every edge line (inner = left of the edge about the
  // Newell normal). Checking all vertices, not only the turn at each corner, also rejects star polygons,
  // whose every corner turns the same way.
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t k1 = k + 1 == n ? 0 : k + 1;
    const Vec3 inward = normalized(cross(nrm, v[k1] - v[k]));
    for (std::size_t j = 0; j < n; ++j) {
      if (j == k || j == k1) continue;
      if (dot(inward, v[j] - v[k]) < -tol)
        return "not convex (vertex " + std::to_string(j) + " is outside edge " + std::to_string(k) + ")";
    }
  }
  return {};
}

}  // namespace dem
