#include "dem/coupling/overlap_area.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace dem::coupling {

double disc_wedge_area(double r, double px, double py, double qx, double qy) {
  const double dx = qx - px, dy = qy - py;
  const double a = dx * dx + dy * dy;
  if (a == 0.0) {
    return 0.0;
  }
  // Where the segment p + t (q - p) crosses the circle: a t^2 + b t + c = 0.
  const double b = 2.0 * (px * dx + py * dy);
  const double c = px * px + py * py - r * r;
  double ts[4] = {0.0, 0.0, 0.0, 1.0};
  int n = 1;
  const double disc = b * b - 4.0 * a * c;
  if (disc > 0.0) {
    // The cancellation-free pair of roots.
    const double s = std::sqrt(disc);
    const double qq = -0.5 * (b + std::copysign(s, b));
    double t1 = qq / a, t2 = qq != 0.0 ? c / qq : t1;
    if (t1 > t2) {
      std::swap(t1, t2);
    }
    if (t1 > 0.0 && t1 < 1.0) {
      ts[n++] = t1;
    }
    if (t2 > 0.0 && t2 < 1.0) {
      ts[n++] = t2;
    }
  }
  ts[n++] = 1.0;
  // Each piece lies wholly inside (a straight triangle) or wholly outside (a circular sector).
  double area = 0.0;
  for (int k = 0; k + 1 < n; ++k) {
    const double ax = px + ts[k] * dx, ay = py + ts[k] * dy;
    const double bx = px + ts[k + 1] * dx, by = py + ts[k + 1] * dy;
    const double mx = 0.5 * (ax + bx), my = 0.5 * (ay + by);
    const double cross = ax * by - ay * bx;
    if (mx * mx + my * my < r * r) { // a tangent piece touches only at its midpoint: outside
      area += 0.5 * cross;
    } else {
      area += 0.5 * r * r * std::atan2(cross, ax * bx + ay * by);
    }
  }
  return area;
}

double disc_triangle_area(double cx, double cy, double r, const std::array<double, 6>& t) {
  if (r <= 0.0) {
    return 0.0;
  }
  const double ax = t[0] - cx, ay = t[1] - cy, bx = t[2] - cx, by = t[3] - cy;
  const double qx = t[4] - cx, qy = t[5] - cy;
  const double s = disc_wedge_area(r, ax, ay, bx, by) + disc_wedge_area(r, bx, by, qx, qy) +
                   disc_wedge_area(r, qx, qy, ax, ay);
  // Round-off can push a piece a few ulps past its bounds.
  const double tri = 0.5 * std::abs((bx - ax) * (qy - ay) - (by - ay) * (qx - ax));
  return std::clamp(std::abs(s), 0.0, std::min(tri, std::numbers::pi * r * r));
}

double polygon_area(const std::vector<double>& p) {
  const std::size_t n = p.size() / 2;
  if (n < 3) {
    return 0.0;
  }
  // Relative to the first vertex: a small grain far from the origin keeps its digits.
  const double x0 = p[0], y0 = p[1];
  double s = 0.0;
  for (std::size_t i = 1; i + 1 < n; ++i) {
    s += (p[2 * i] - x0) * (p[2 * i + 3] - y0) - (p[2 * i + 2] - x0) * (p[2 * i + 1] - y0);
  }
  return 0.5 * std::abs(s);
}

void clip_left_of(const std::vector<double>& poly, double ax, double ay, double bx, double by,
                  std::vector<double>& out) {
  out.clear();
  const std::size_t n = poly.size() / 2;
  if (n == 0) {
    return;
  }
  const double ex = bx - ax, ey = by - ay;
  auto side = [&](std::size_t i) { return ex * (poly[2 * i + 1] - ay) - ey * (poly[2 * i] - ax); };
  double sp = side(n - 1);
  for (std::size_t i = 0, prev = n - 1; i < n; prev = i, ++i) {
    const double si = side(i);
    if ((si >= 0.0) != (sp >= 0.0)) {
      // The edge prev -> i crosses the line: keep the crossing point.
      const double t = sp / (sp - si);
      out.push_back(poly[2 * prev] + t * (poly[2 * i] - poly[2 * prev]));
      out.push_back(poly[2 * prev + 1] + t * (poly[2 * i + 1] - poly[2 * prev + 1]));
    }
    if (si >= 0.0) {
      out.push_back(poly[2 * i]);
      out.push_back(poly[2 * i + 1]);
    }
    sp = si;
  }
}

double polygon_triangle_area(const std::vector<double>& polygon, const std::array<double, 6>& t) {
  // Clip against a counter-clockwise triangle so "left of each edge" is the inside.
  // Clip in a frame at the polygon's first vertex, so the intersection points of a small grain
  // far from the origin keep their digits.
  if (polygon.size() < 6) {
    return 0.0;
  }
  const double x0 = polygon[0], y0 = polygon[1];
  std::array<double, 6> c{t[0] - x0, t[1] - y0, t[2] - x0, t[3] - y0, t[4] - x0, t[5] - y0};
  if ((c[2] - c[0]) * (c[5] - c[1]) - (c[3] - c[1]) * (c[4] - c[0]) < 0.0) {
    std::swap(c[2], c[4]);
    std::swap(c[3], c[5]);
  }
  std::vector<double> a(polygon.size()), b;
  for (std::size_t k = 0; k < polygon.size(); k += 2) {
    a[k] = polygon[k] - x0, a[k + 1] = polygon[k + 1] - y0;
  }
  for (int k = 0; k < 3 && !a.empty(); ++k) {
    const int j = (k + 1) % 3;
    clip_left_of(a, c[2 * k], c[2 * k + 1], c[2 * j], c[2 * j + 1], b);
    a.swap(b);
  }
  return a.size() >= 6 ? polygon_area(a) : 0.0;
}

} // namespace dem::coupling
