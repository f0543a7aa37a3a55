#pragma once
/// Convex polygons: the shape of a polygonal grain (body frame, centroid at the origin) and the
/// plain geometry its contacts need (area, centroid, second moment, convex clipping).
/// Vertices are counter-clockwise.

#include <cstddef>
#include <vector>

namespace dem {

/// A convex polygon in its body frame: centroid at the origin, vertices counter-clockwise.
struct Polygon {
  std::vector<double> vx, vy; ///< m, vertices relative to the centroid
  double area = 0.0;          ///< m^2
  /// m^4, polar second moment of area about the centroid, int (x^2 + y^2) dA; the moment of
  /// inertia of the grain is density * thickness * second_moment.
  double second_moment = 0.0;
  double bounding_radius = 0.0; ///< m, largest vertex distance from the centroid

  std::size_t n_vertices() const { return vx.size(); }
  /// m, the largest lever arm a contact's normal force can have about the centroid: the
  /// normal at a point of edge e is e's normal (or, at a vertex, in the cone between its two
  /// edges' normals), so the arm |(p - c) x n| is at most the largest |v . t_e| over each edge's
  /// end points v (t_e along the edge). r/2 for a regular hexagon of circumradius r, r/sqrt(2)
  /// for a square, half the long side for a long rectangle.
  double lever_arm() const;
  /// Builds a body-frame polygon from world vertices (any convex, counter-clockwise list):
  /// shifts them to the centroid and fills area, second moment and bounding radius. Returns
  /// the centroid (cx, cy) it removed. Throws std::invalid_argument for fewer than 3 vertices,
  /// clockwise order, zero area or a non-convex list.
  static Polygon from_vertices(std::vector<double> x, std::vector<double> y, double* cx = nullptr,
                               double* cy = nullptr);
};

/// Signed area (m^2, positive counter-clockwise) of the closed polygon (x[k], y[k]).
double polygon_area(const double* x, const double* y, std::size_t n);
/// Area (m^2) and centroid (m) in one pass; the centroid is the mean vertex for zero area.
inline void polygon_area_centroid(const double* x, const double* y, std::size_t n, double& area,
                                  double& cx, double& cy) {
  area = cx = cy = 0.0;
  if (n == 0) {
    return;
  }
  // Relative to the first vertex, so a small polygon far from the origin keeps its digits.
  const double x0 = x[0], y0 = y[0];
  double a2 = 0.0, sx = 0.0, sy = 0.0;
  for (std::size_t k = 1; k + 1 < n; ++k) {
    const double ax = x[k] - x0, ay = y[k] - y0, bx = x[k + 1] - x0, by = y[k + 1] - y0;
    const double c = ax * by - bx * ay;
    a2 += c;
    sx += c * (ax + bx);
    sy += c * (ay + by);
  }
  area = 0.5 * a2;
  if (a2 != 0.0) {
    const double f = 1.0 / (3.0 * a2); // one division (inline: once per polygon contact)
    cx = x0 + sx * f;
    cy = y0 + sy * f;
  } else {
    for (std::size_t k = 0; k < n; ++k) {
      cx += x[k];
      cy += y[k];
    }
    cx /= static_cast<double>(n);
    cy /= static_cast<double>(n);
  }
}

/// Polar second moment of area about the origin, m^4 (counter-clockwise vertices).
double polygon_second_moment(const double* x, const double* y, std::size_t n);

/// Sutherland-Hodgman: clips the polygon (sx, sy) by the convex counter-clockwise polygon
/// (cx, cy); the result (the intersection, counter-clockwise, possibly empty) goes to (ox, oy).
/// `tx`, `ty` are scratch. Reuses the vectors' storage, so a contact loop does not allocate.
void clip_convex(const double* sx, const double* sy, std::size_t ns, const double* cx,
                 const double* cy, std::size_t nc, std::vector<double>& ox, std::vector<double>& oy,
                 std::vector<double>& tx, std::vector<double>& ty);

/// Clips the polygon by the half-plane (p - p0) . n >= 0 (keeps the side n points to).
void clip_half_plane(const double* sx, const double* sy, std::size_t ns, double x0, double y0,
                     double nx, double ny, std::vector<double>& ox, std::vector<double>& oy);

} // namespace dem
