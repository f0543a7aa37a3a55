#include "dem/wall.hpp"

#include <algorithm>
#include <cmath>

namespace dem {

Wall Wall::line(double px, double py, double nx, double ny) {
  const double len = std::hypot(nx, ny);
  Wall w;
  w.kind = Kind::Line;
  w.x0 = px;
  w.y0 = py;
  w.x1 = len > 0.0 ? nx / len : 0.0;
  w.y1 = len > 0.0 ? ny / len : 0.0;
  return w;
}

Wall Wall::segment(double ax, double ay, double bx, double by) {
  Wall w;
  w.kind = Kind::Segment;
  w.x0 = ax;
  w.y0 = ay;
  w.x1 = bx;
  w.y1 = by;
  return w;
}

void Wall::closest(double px, double py, double& dist, double& nx, double& ny) const {
  if (kind == Kind::Line) {
    nx = x1;
    ny = y1;
    dist = (px - x0) * nx + (py - y0) * ny;
    return;
  }
  const double ex = x1 - x0, ey = y1 - y0;
  const double len2 = ex * ex + ey * ey;
  double s = len2 > 0.0 ? ((px - x0) * ex + (py - y0) * ey) / len2 : 0.0;
  s = std::clamp(s, 0.0, 1.0);
  const double dx = px - (x0 + s * ex), dy = py - (y0 + s * ey);
  dist = std::hypot(dx, dy);
  if (dist > 0.0) {
    nx = dx / dist;
    ny = dy / dist;
  } else { // centre on the segment: push along the segment's left normal
    const double len = std::sqrt(len2);
    nx = -ey / len;
    ny = ex / len;
  }
}

} // namespace dem
