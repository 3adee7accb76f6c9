#pragma once
// Geometry of a planar convex polygon wall (thesis A.3, figure A.3.2): a ball touches the wall at the point of
// the polygon nearest to its centre, which lies on the face, on an edge or at a vertex.
#include <string>
#include <vector>

#include "core/vec3.hpp"

namespace dem {

enum class PolygonFeature { Face, Edge, Vertex };

struct PolygonPoint {
  Vec3 point;              // nearest point of the polygon
  PolygonFeature feature;  // where it lies
  int index;               // Edge: edge k joins vertices k and (k+1) % n; Vertex: vertex k; Face: -1
  double distance;         // |p - point| (for Face, the unsigned distance to the plane)
};

// What nearest_point() needs of a polygon's edges, computed once per pose (Wall keeps them): edge k's vector
// e_k = v[k+1] - v[k], its normal in the plane, normal x e_k, and e_k . e_k, each as nearest_point() computed it
// per call before, so the results are the same bits.
struct PolygonEdges {
  std::vector<Vec3> edge, side;
  std::vector<double> length2;
};
void prepare_edges(const Vec3* v, int n, const Vec3& normal, PolygonEdges& e);

// Nearest point of the polygon v[0..n-1] (n >= 3, planar and convex, vertices in order around the boundary)
// to p. `normal` is the unit normal; its orientation does not matter here; `e` its edges (prepare_edges). A point of
// the boundary itself (projection exactly on an edge) counts as Face. Allocates nothing; O(n).
PolygonPoint nearest_point(const Vec3* v, int n, const Vec3& normal, const PolygonEdges& e, const Vec3& p);
// The same, preparing the edges on each call (for tests and one-off queries).
PolygonPoint nearest_point(const Vec3* v, int n, const Vec3& normal, const Vec3& p);

// Unit normal by Newell's method (sum of cross products around the boundary, i.e. twice the vector area),
// oriented by the right-hand rule over the vertex order. Zero vector if the polygon has no area.
Vec3 polygon_normal(const std::vector<Vec3>& v);

// Empty string if v is a valid wall polygon; otherwise the reason: fewer than 3 vertices, a non-finite or
// repeated vertex, zero area, not planar, or not convex (including self-intersecting). Tolerances are
// rel_tol times the polygon's size (bounding-box diagonal); collinear consecutive vertices are accepted.
std::string check_planar_convex(const std::vector<Vec3>& v, double rel_tol = 1e-9);

}  // namespace dem
