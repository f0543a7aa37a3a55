#include "dem/polygon.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace dem {

double Polygon::lever_arm() const {
  const std::size_t n = vx.size();
  double arm = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t m = (k + 1) % n;
    const double ex = vx[m] - vx[k], ey = vy[m] - vy[k], len = std::hypot(ex, ey);
    if (len > 0.0) {
      arm = std::max(
          {arm, std::abs(vx[k] * ex + vy[k] * ey) / len, std::abs(vx[m] * ex + vy[m] * ey) / len});
    }
  }
  return arm;
}

double polygon_area(const double* x, const double* y, std::size_t n) {
  double a = 0.0;
  for (std::size_t k = 0, l = n - 1; k < n; l = k++) {
    a += x[l] * y[k] - x[k] * y[l];
  }
  return 0.5 * a;
}

double polygon_second_moment(const double* x, const double* y, std::size_t n) {
  // Sum over the triangles (origin, v_l, v_k): c/12 (|v_l|^2 + v_l.v_k + |v_k|^2).
  double j = 0.0;
  for (std::size_t k = 0, l = n - 1; k < n; l = k++) {
    const double c = x[l] * y[k] - x[k] * y[l];
    j += c * (x[l] * x[l] + y[l] * y[l] + x[l] * x[k] + y[l] * y[k] + x[k] * x[k] + y[k] * y[k]);
  }
  return j / 12.0;
}

Polygon Polygon::from_vertices(std::vector<double> x, std::vector<double> y, double* cx_out,
                               double* cy_out) {
  const std::size_t n = x.size();
  if (n < 3 || y.size() != n) {
    throw std::invalid_argument("polygon: " + std::to_string(n) +
                                " vertices; at least 3 are needed");
  }
  double area, cx, cy;
  polygon_area_centroid(x.data(), y.data(), n, area, cx, cy);
  if (!(area > 0.0)) {
    throw std::invalid_argument("polygon: area " + std::to_string(area) +
                                " m^2; vertices must be counter-clockwise with a positive area");
  }
  double scale = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    scale = std::max(scale, std::hypot(x[k] - cx, y[k] - cy));
  }
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t l = (k + n - 1) % n, m = (k + 1) % n;
    const double turn = (x[k] - x[l]) * (y[m] - y[k]) - (y[k] - y[l]) * (x[m] - x[k]);
    // Collinear vertices (a turn of zero, e.g. m = 1 samples on a rhombus side) are allowed.
    if (turn < -1e-12 * scale * scale) {
      throw std::invalid_argument("polygon: vertex " + std::to_string(k) +
                                  " turns clockwise; the polygon is not convex");
    }
  }
  Polygon p;
  for (std::size_t k = 0; k < n; ++k) {
    x[k] -= cx;
    y[k] -= cy;
  }
  p.vx = std::move(x);
  p.vy = std::move(y);
  p.area = area;
  p.second_moment = polygon_second_moment(p.vx.data(), p.vy.data(), n);
  p.bounding_radius = scale;
  if (cx_out) {
    *cx_out = cx;
  }
  if (cy_out) {
    *cy_out = cy;
  }
  return p;
}

void clip_half_plane(const double* sx, const double* sy, std::size_t ns, double x0, double y0,
                     double nx, double ny, std::vector<double>& ox, std::vector<double>& oy) {
  ox.clear();
  oy.clear();
  if (ns == 0) {
    return;
  }
  double dl = (sx[ns - 1] - x0) * nx + (sy[ns - 1] - y0) * ny;
  for (std::size_t k = 0, l = ns - 1; k < ns; l = k++) {
    const double dk = (sx[k] - x0) * nx + (sy[k] - y0) * ny;
    const bool in_k = dk >= 0.0, in_l = dl >= 0.0;
    if (in_k != in_l) { // the edge l -> k crosses the line
      const double s = dl / (dl - dk);
      ox.push_back(sx[l] + s * (sx[k] - sx[l]));
      oy.push_back(sy[l] + s * (sy[k] - sy[l]));
    }
    if (in_k) {
      ox.push_back(sx[k]);
      oy.push_back(sy[k]);
    }
    dl = dk;
  }
}

void clip_convex(const double* sx, const double* sy, std::size_t ns, const double* cx,
                 const double* cy, std::size_t nc, std::vector<double>& ox, std::vector<double>& oy,
                 std::vector<double>& tx, std::vector<double>& ty) {
  ox.assign(sx, sx + ns);
  oy.assign(sy, sy + ns);
  for (std::size_t k = 0, l = nc - 1; k < nc && !ox.empty(); l = k++) {
    // Inward normal of the counter-clockwise edge l -> k: (-ey, ex).
    const double ex = cx[k] - cx[l], ey = cy[k] - cy[l];
    // Most edges of a contact leave the polygon whole (the overlap is near one or two of
    // them): then the clip would copy it unchanged, vertex for vertex, so it is skipped.
    bool whole = true;
    for (std::size_t q = 0; q < ox.size() && whole; ++q) {
      whole = (ox[q] - cx[l]) * -ey + (oy[q] - cy[l]) * ex >= 0.0;
    }
    if (whole) {
      continue;
    }
    tx.swap(ox);
    ty.swap(oy);
    clip_half_plane(tx.data(), ty.data(), tx.size(), cx[l], cy[l], -ey, ex, ox, oy);
  }
}

} // namespace dem
