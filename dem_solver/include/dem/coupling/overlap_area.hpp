#pragma once
/// Exact areas of a particle's shape inside a triangle: a disc (the circle's intersection with
/// the triangle), or a convex polygon (Sutherland-Hodgman clipping by the triangle's edges).

#include <array>
#include <vector>

namespace dem::coupling {

/// Area (m^2) of the disc of radius r centred at (cx, cy) inside the triangle a, b, c (either
/// orientation). Exact up to round-off, including the disc inside the triangle, the triangle
/// inside the disc and tangencies.
double disc_triangle_area(double cx, double cy, double r, const std::array<double, 6>& tri);

/// Signed area (m^2) of the disc of radius r centred at the origin intersected with the
/// triangle (origin, p, q): positive when p -> q turns counter-clockwise about the origin.
double disc_wedge_area(double r, double px, double py, double qx, double qy);

/// Area (m^2) of a convex polygon (vertices x0 y0 x1 y1 ..., world coordinates, either
/// orientation) inside the triangle a, b, c.
double polygon_triangle_area(const std::vector<double>& polygon, const std::array<double, 6>& tri);

/// Shoelace area of a simple polygon (vertices x0 y0 x1 y1 ...), m^2, always >= 0.
double polygon_area(const std::vector<double>& polygon);

/// Sutherland-Hodgman: the part of the convex polygon `poly` on the left of the directed line
/// (ax, ay) -> (bx, by), written to `out`.
void clip_left_of(const std::vector<double>& poly, double ax, double ay, double bx, double by,
                  std::vector<double>& out);

} // namespace dem::coupling
