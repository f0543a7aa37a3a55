#include "dem/polygon_contact.hpp"

#include "contact/law.hpp"
#include "dem/system.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace dem {

namespace {

// The chord vector N = sum over the overlap's edges lying on the clipping shape's boundary of
// (outward normal x length). Those edges run from one boundary crossing to the other, so |N|
// is the chord length and N is perpendicular to it, pointing out of the clipping shape.
// `lx, ly, lnx, lny` are points and unit inward normals of the clipping boundary's lines.
void chord_vector(const std::vector<double>& ox, const std::vector<double>& oy, const double* lx,
                  const double* ly, const double* lnx, const double* lny, std::size_t nl,
                  double tol, double& cx, double& cy) {
  cx = cy = 0.0;
  const std::size_t n = ox.size();
  for (std::size_t k = 0, l = n - 1; k < n; l = k++) {
    const double mx = 0.5 * (ox[k] + ox[l]), my = 0.5 * (oy[k] + oy[l]);
    bool on = false;
    for (std::size_t q = 0; q < nl && !on; ++q) {
      on = std::abs((mx - lx[q]) * lnx[q] + (my - ly[q]) * lny[q]) <= tol;
    }
    if (on) {
      cx += oy[k] - oy[l];
      cy -= ox[k] - ox[l];
    }
  }
}

// m, the polygon's size: its largest vertex distance from its first vertex (the scale of the
// chord test's tolerance).
double span(const double* x, const double* y, std::size_t n) {
  double d = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    d = std::max(d, std::hypot(x[k] - x[0], y[k] - y[0]));
  }
  return d;
}

// Area, centroid, normal and chord of the overlap polygon (ox, oy) of n vertices, given its
// chord vector (cx, cy).
bool finish(const double* ox, const double* oy, std::size_t n, double cx, double cy, double fdx,
            double fdy, OverlapGeometry& g) {
  if (n < 3) {
    return false;
  }
  polygon_area_centroid(ox, oy, n, g.area, g.px, g.py);
  if (!(g.area > 0.0)) {
    return false;
  }
  // Chords are a grain's size (1e-6..1 m): their squares neither overflow nor underflow.
  const double len = std::sqrt(cx * cx + cy * cy);
  // No chord: one shape holds the other (a deep, abnormal overlap); push along the given
  // direction with the chord of a square of the overlap's area.
  if (len * len > 1e-12 * g.area) {
    const double inv = 1.0 / len;
    g.chord = len;
    g.nx = cx * inv;
    g.ny = cy * inv;
  } else {
    const double f = std::hypot(fdx, fdy);
    g.chord = std::sqrt(g.area);
    g.nx = f > 0.0 ? fdx / f : 1.0;
    g.ny = f > 0.0 ? fdy / f : 0.0;
  }
  return true;
}

bool finish(const std::vector<double>& ox, const std::vector<double>& oy, double cx, double cy,
            double fdx, double fdy, OverlapGeometry& g) {
  return finish(ox.data(), oy.data(), ox.size(), cx, cy, fdx, fdy, g);
}

// Unit inward normals of the edges of a counter-clockwise polygon (edge k runs from vertex
// k - 1 to k) and its longest edge.
double edge_normals(const double* x, const double* y, std::size_t n, double* nx, double* ny) {
  double scale = 0.0;
  for (std::size_t k = 0, l = n - 1; k < n; l = k++) {
    const double ex = x[k] - x[l], ey = y[k] - y[l], e = std::sqrt(ex * ex + ey * ey);
    nx[k] = -ey / e;
    ny[k] = ex / e;
    scale = std::max(scale, e);
  }
  return scale;
}

// m, the radius of the largest circle about (cx, cy) inside the polygon: its least distance
// to an edge line (unit inward normals nx, ny).
double inner_radius(const double* x, const double* y, double cx, double cy, std::size_t n,
                    const double* nx, const double* ny) {
  double r = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0, l = n - 1; k < n; l = k++) {
    r = std::min(r, (cx - x[l]) * nx[k] + (cy - y[l]) * ny[k]);
  }
  return std::max(r, 0.0);
}

} // namespace

bool polygon_overlap(const ShapeView& a, const ShapeView& b, double fdx, double fdy,
                     OverlapGeometry& g, OverlapScratch& s, std::uint16_t* apart) {
  // Sutherland-Hodgman of a by b's edge lines, each vertex tagged with the line its outgoing
  // edge lies on (-1: a part of one of a's edges), so the chord vector is the sum over the
  // tagged edges, with no search of b's lines afterwards.
  const std::size_t cap = a.n + b.n + 1; // a convex clip adds at most one vertex per line
  if (s.ox.size() < cap) {
    for (auto* v : {&s.ox, &s.oy, &s.tx, &s.ty, &s.dist}) {
      v->resize(cap);
    }
    s.otag.resize(cap);
    s.ttag.resize(cap);
    s.untagged.assign(cap, -1);
  }
  // Separating axes before any clip: most pairs of a dense list that do not touch (their
  // bounding circles overlap, the shapes do not) are apart along the normal of the edge of
  // either shape that faces the other, found for two dot products per vertex instead of a
  // clip (random hexagons 1.9 r apart: 363 ns per touching contact instead of 519). Not tried
  // when the inscribed circles overlap (the pair touches: a dense lattice would pay for it).
  // Needs both centres and a's normals (a view from the kernel).
  const double ux = a.cx - b.cx, uy = a.cy - b.cy; // from b to a
  const double reach = a.inner + b.inner; // closer than that, the two inscribed circles overlap
  if (a.radius < std::numeric_limits<double>::infinity() && b.radius > 0.0 && a.nx &&
      ux * ux + uy * uy >= reach * reach) {
    // Whether edge q of `sh` has every vertex of `o` outside its line.
    const auto edge_separates = [](const ShapeView& sh, std::size_t q, const ShapeView& o) {
      const std::size_t l = q == 0 ? sh.n - 1 : q - 1;
      const double x0 = sh.x[l], y0 = sh.y[l], nx = sh.nx[q], ny = sh.ny[q];
      for (std::size_t k = 0; k < o.n; ++k) {
        if ((o.x[k] - x0) * nx + (o.y[k] - y0) * ny >= 0.0) {
          return false;
        }
      }
      return true;
    };
    // The edge of `sh` whose outward normal (-nx, -ny) points most along (dx, dy).
    const auto facing = [](const ShapeView& sh, double dx, double dy) {
      std::size_t q = 0;
      double best = std::numeric_limits<double>::infinity();
      for (std::size_t k = 0; k < sh.n; ++k) {
        const double c = sh.nx[k] * dx + sh.ny[k] * dy; // most negative: most facing
        if (c < best) {
          best = c;
          q = k;
        }
      }
      return q;
    };
    // The edge that proved the pair apart at its last evaluation (`apart`, kept per list
    // entry: 1 + q for b's edge q, kOfA | (1 + q) for a's) most often still does: a near miss
    // then costs one edge's test instead of the search for the facing edges.
    constexpr std::uint16_t kOfA = 0x8000;
    if (apart && *apart != 0) {
      const bool of_a = (*apart & kOfA) != 0;
      const std::size_t q = (*apart & ~kOfA) - 1u;
      if (of_a ? q < a.n && edge_separates(a, q, b) : q < b.n && edge_separates(b, q, a)) {
        return false;
      }
    }
    if (const std::size_t q = facing(b, ux, uy); edge_separates(b, q, a)) {
      if (apart) {
        *apart = static_cast<std::uint16_t>(1 + q);
      }
      return false;
    }
    if (const std::size_t q = facing(a, -ux, -uy); edge_separates(a, q, b)) {
      if (apart) {
        *apart = static_cast<std::uint16_t>(kOfA | (1 + q));
      }
      return false;
    }
  }
  if (apart) {
    *apart = 0;
  }
  const double* cx = a.x;
  const double* cy = a.y;
  const int* ctag = s.untagged.data(); // a's own edges until the first clip
  std::size_t n = a.n;
  double* dist = s.dist.data();
  // Far below any overlap depth that carries a force, far above round-off of the clipping.
  const double tol = 1e-9 * b.scale;
  bool to_o = true; // which buffer the next clip writes
  for (std::size_t q = 0, l = b.n - 1; q < b.n; l = q++) {
    const double x0 = b.x[l], y0 = b.y[l], nx = b.nx[q], ny = b.ny[q];
    // a's bounding circle inside the half-plane: the line cannot cut a (most of b's lines).
    if ((a.cx - x0) * nx + (a.cy - y0) * ny >= a.radius) {
      continue;
    }
    double dmin = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < n; ++k) {
      const double d = (cx[k] - x0) * nx + (cy[k] - y0) * ny;
      dist[k] = d;
      dmin = std::min(dmin, d);
    }
    if (dmin > tol) {
      continue; // the clip would copy a unchanged (and no edge of a lies on the line)
    }
    double* ox = to_o ? s.ox.data() : s.tx.data();
    double* oy = to_o ? s.oy.data() : s.ty.data();
    int* otag = to_o ? s.otag.data() : s.ttag.data();
    std::size_t m = 0;
    for (std::size_t k = 0, j = n - 1; k < n; j = k++) {
      const double dj = dist[j], dk = dist[k];
      const bool in_j = dj >= 0.0, in_k = dk >= 0.0;
      if (in_j != in_k) { // the edge j -> k crosses the line
        const double t = dj / (dj - dk);
        ox[m] = cx[j] + t * (cx[k] - cx[j]);
        oy[m] = cy[j] + t * (cy[k] - cy[j]);
        otag[m++] = in_j ? static_cast<int>(q) : ctag[j]; // leaving: along the line
      }
      if (in_k) {
        ox[m] = cx[k];
        oy[m] = cy[k];
        // An edge of a lying on the line (both ends on it) is a part of b's boundary too.
        const std::size_t kn = k + 1 == n ? 0 : k + 1;
        otag[m++] =
            std::abs(dk) <= tol && std::abs(dist[kn]) <= tol ? static_cast<int>(q) : ctag[k];
      }
    }
    if (m < 3) {
      return false;
    }
    cx = ox;
    cy = oy;
    ctag = otag;
    n = m;
    to_o = !to_o;
  }
  // The chord vector: sum over the overlap's edges on b's boundary of (outward normal x
  // length). Those edges run from one boundary crossing to the other, so its length is the
  // chord's and it is perpendicular to the chord, pointing out of b.
  double chx = 0.0, chy = 0.0;
  for (std::size_t k = 0; k < n; ++k) {
    if (ctag[k] >= 0) {
      const std::size_t kn = k + 1 == n ? 0 : k + 1;
      chx += cy[kn] - cy[k];
      chy -= cx[kn] - cx[k];
    }
  }
  return finish(cx, cy, n, chx, chy, fdx, fdy, g);
}

bool polygon_overlap(const double* xi, const double* yi, std::size_t ni, const double* xj,
                     const double* yj, std::size_t nj, double fdx, double fdy, OverlapGeometry& g,
                     OverlapScratch& s) {
  s.bnx.resize(nj);
  s.bny.resize(nj);
  ShapeView a{xi, yi, nullptr, nullptr, ni, 0.0, 0.0, std::numeric_limits<double>::infinity(), 0.0};
  ShapeView b{xj, yj, s.bnx.data(), s.bny.data(), nj, 0.0, 0.0, 0.0, 0.0};
  b.scale = edge_normals(xj, yj, nj, s.bnx.data(), s.bny.data());
  return polygon_overlap(a, b, fdx, fdy, g, s);
}

bool half_plane_overlap(const double* xi, const double* yi, std::size_t ni, double x0, double y0,
                        double nx, double ny, OverlapGeometry& g, OverlapScratch& s) {
  clip_half_plane(xi, yi, ni, x0, y0, -nx, -ny, s.ox, s.oy);
  if (s.ox.size() < 3) {
    return false;
  }
  double cx, cy;
  const double inx = -nx, iny = -ny; // the wall's solid side is the clipping region
  chord_vector(s.ox, s.oy, &x0, &y0, &inx, &iny, 1, 1e-9 * span(xi, yi, ni), cx, cy);
  if (!finish(s.ox, s.oy, cx, cy, nx, ny, g)) {
    return false;
  }
  g.nx = nx; // exact, whatever the round-off of the chord
  g.ny = ny;
  return true;
}

void disc_polygon(double x, double y, double r, std::vector<double>& vx, std::vector<double>& vy) {
  constexpr int k = disc_polygon_vertices;
  // The unit k-gon and the area factor, once: the same values the per-call cos and sin gave
  // (32 of each per disc-polygon pair, most of such a pair's cost).
  struct Unit {
    double c[k], s[k], area_factor;
    Unit() {
      for (int q = 0; q < k; ++q) {
        const double t = 2.0 * std::numbers::pi * q / k;
        c[q] = std::cos(t);
        s[q] = std::sin(t);
      }
      // Circumradius of the regular k-gon with the disc's area: pi r^2 = k/2 R^2 sin(2 pi / k).
      area_factor = std::sqrt(2.0 * std::numbers::pi / (k * std::sin(2.0 * std::numbers::pi / k)));
    }
  };
  static const Unit unit;
  const double big_r = r * unit.area_factor;
  vx.resize(k);
  vy.resize(k);
  for (int q = 0; q < k; ++q) {
    vx[static_cast<std::size_t>(q)] = x + big_r * unit.c[q];
    vy[static_cast<std::size_t>(q)] = y + big_r * unit.s[q];
  }
}

bool segment_overlap(const double* xi, const double* yi, std::size_t ni, double cx, double cy,
                     const Wall& w, OverlapGeometry& g, OverlapScratch& s) {
  const double ex = w.x1 - w.x0, ey = w.y1 - w.y0, len = std::hypot(ex, ey);
  if (!(len > 0.0)) {
    return false;
  }
  const double ux = ex / len, uy = ey / len;
  double nx = -uy, ny = ux;
  if ((cx - w.x0) * nx + (cy - w.y0) * ny < 0.0) {
    nx = -nx;
    ny = -ny;
  }
  clip_half_plane(xi, yi, ni, w.x0, w.y0, -nx, -ny, s.ox, s.oy); // behind the line
  if (s.ox.size() < 3) {
    return false;
  }
  clip_half_plane(s.ox.data(), s.oy.data(), s.ox.size(), w.x0, w.y0, ux, uy, s.tx, s.ty);
  if (s.tx.size() < 3) {
    return false;
  }
  clip_half_plane(s.tx.data(), s.ty.data(), s.tx.size(), w.x1, w.y1, -ux, -uy, s.ox, s.oy);
  if (s.ox.size() < 3) {
    return false;
  }
  double chx, chy;
  const double inx = -nx, iny = -ny;
  chord_vector(s.ox, s.oy, &w.x0, &w.y0, &inx, &iny, 1, 1e-9 * span(xi, yi, ni), chx, chy);
  if (!finish(s.ox, s.oy, chx, chy, nx, ny, g)) {
    return false;
  }
  g.nx = nx;
  g.ny = ny;
  return true;
}

void world_vertices(const Particles& p, std::size_t k, double sx, double sy,
                    std::vector<double>& vx, std::vector<double>& vy) {
  const double cx = p.x[k] + sx, cy = p.y[k] + sy;
  const Polygon* shape_k = p.polygon_at(k);
  if (!shape_k) {
    disc_polygon(cx, cy, p.radius[k], vx, vy);
    return;
  }
  const Polygon& poly = *shape_k;
  const double c = std::cos(p.theta[k]), s = std::sin(p.theta[k]);
  const std::size_t n = poly.n_vertices();
  vx.resize(n);
  vy.resize(n);
  for (std::size_t q = 0; q < n; ++q) {
    vx[q] = cx + c * poly.vx[q] - s * poly.vy[q];
    vy[q] = cy + s * poly.vx[q] + c * poly.vy[q];
  }
}

void PolygonPoses::update(const Particles& p) {
  const std::size_t n = p.size();
#pragma omp single
  {
    // Each shape's edge normals in its body frame, longest edge and inscribed radius, from its
    // vertices alone: computed again only when a shape changed (the packing grows them in
    // place; a scene of grains each with its own shape has as many shapes as grains, whose
    // square roots would be a tenth of a polygon step), which a comparison with the vertices
    // they were computed from finds for a read of them.
    bool same = shape_start.size() == p.polygons.size() + 1;
    for (std::size_t s = 0; same && s < p.polygons.size(); ++s) {
      const Polygon& poly = p.polygons[s];
      const std::size_t v0 = shape_start[s];
      same = shape_start[s + 1] - v0 == poly.n_vertices() &&
             std::equal(poly.vx.begin(), poly.vx.end(), body_x.begin() + v0) &&
             std::equal(poly.vy.begin(), poly.vy.end(), body_y.begin() + v0);
    }
    if (!same) {
      shape_start.resize(p.polygons.size() + 1);
      std::size_t v = 0;
      for (std::size_t s = 0; s < p.polygons.size(); ++s) {
        shape_start[s] = static_cast<std::uint32_t>(v);
        v += p.polygons[s].n_vertices();
      }
      shape_start[p.polygons.size()] = static_cast<std::uint32_t>(v);
      for (auto* a : {&body_x, &body_y, &body_nx, &body_ny}) {
        a->resize(v);
      }
      shape_scale.resize(p.polygons.size());
      shape_inner.resize(p.polygons.size());
      for (std::size_t s = 0; s < p.polygons.size(); ++s) {
        const Polygon& poly = p.polygons[s];
        std::copy(poly.vx.begin(), poly.vx.end(), body_x.begin() + shape_start[s]);
        std::copy(poly.vy.begin(), poly.vy.end(), body_y.begin() + shape_start[s]);
        shape_scale[s] = edge_normals(poly.vx.data(), poly.vy.data(), poly.n_vertices(),
                                      &body_nx[shape_start[s]], &body_ny[shape_start[s]]);
        shape_inner[s] = inner_radius(poly.vx.data(), poly.vy.data(), 0.0, 0.0, poly.n_vertices(),
                                      &body_nx[shape_start[s]], &body_ny[shape_start[s]]);
      }
    }
    start.resize(n + 1);
    shape.resize(n);
    std::uint32_t u = 0;
    for (std::size_t k = 0; k < n; ++k) {
      start[k] = u;
      if (p.shape[k] == ShapeKind::Polygon) {
        const Polygon* poly = p.polygon_at(k);
        shape[k] = static_cast<std::uint32_t>(poly - p.polygons.data());
        u += static_cast<std::uint32_t>(poly->n_vertices());
      }
    }
    start[n] = u;
    for (auto* a : {&x, &y, &nx, &ny}) {
      a->resize(u);
    }
  }
#pragma omp for schedule(static)
  for (long kl = 0; kl < static_cast<long>(n); ++kl) {
    const auto k = static_cast<std::size_t>(kl);
    const std::size_t v0 = start[k], nv = start[k + 1] - v0;
    if (nv == 0) {
      continue;
    }
    const Polygon& poly = p.polygons[shape[k]];
    const double* bnx = &body_nx[shape_start[shape[k]]];
    const double* bny = &body_ny[shape_start[shape[k]]];
    const double c = std::cos(p.theta[k]), sn = std::sin(p.theta[k]);
    for (std::size_t q = 0; q < nv; ++q) {
      x[v0 + q] = p.x[k] + c * poly.vx[q] - sn * poly.vy[q];
      y[v0 + q] = p.y[k] + sn * poly.vx[q] + c * poly.vy[q];
      nx[v0 + q] = c * bnx[q] - sn * bny[q];
      ny[v0 + q] = sn * bnx[q] + c * bny[q];
    }
  }
}

std::size_t PolygonPoses::bytes() const {
  std::size_t b =
      (start.capacity() + shape.capacity() + shape_start.capacity()) * sizeof(std::uint32_t);
  for (const auto* v :
       {&x, &y, &nx, &ny, &body_x, &body_y, &body_nx, &body_ny, &shape_scale, &shape_inner}) {
    b += v->capacity() * sizeof(double);
  }
  return b;
}

namespace {

// The view of particle k shifted by (sx, sy): its cached pose (copied only when shifted, a
// periodic image), or a disc's area-equivalent polygon built in (vx, vy, vnx, vny).
ShapeView particle_view(const Particles& p, const PolygonPoses& poses, std::size_t k, double sx,
                        double sy, std::vector<double>& vx, std::vector<double>& vy,
                        std::vector<double>& vnx, std::vector<double>& vny) {
  ShapeView v;
  v.cx = p.x[k] + sx;
  v.cy = p.y[k] + sy;
  const std::size_t v0 = poses.start[k], nv = poses.start[k + 1] - v0;
  if (nv == 0) {
    disc_polygon(v.cx, v.cy, p.radius[k], vx, vy);
    vnx.resize(vx.size());
    vny.resize(vx.size());
    v.n = vx.size();
    v.scale = edge_normals(vx.data(), vy.data(), v.n, vnx.data(), vny.data());
    v.x = vx.data();
    v.y = vy.data();
    v.nx = vnx.data();
    v.ny = vny.data();
    // The 32-gon's vertices lie on its circumradius, a little beyond r.
    v.radius = std::hypot(vx[0] - v.cx, vy[0] - v.cy) * (1.0 + 1e-12);
    v.inner = inner_radius(v.x, v.y, v.cx, v.cy, v.n, v.nx, v.ny);
    return v;
  }
  v.n = nv;
  v.nx = &poses.nx[v0];
  v.ny = &poses.ny[v0];
  v.scale = poses.shape_scale[poses.shape[k]];
  v.inner = poses.shape_inner[poses.shape[k]];
  v.radius = p.radius[k];
  if (sx == 0.0 && sy == 0.0) {
    v.x = &poses.x[v0];
    v.y = &poses.y[v0];
  } else {
    vx.resize(nv);
    vy.resize(nv);
    for (std::size_t q = 0; q < nv; ++q) {
      vx[q] = poses.x[v0 + q] + sx;
      vy[q] = poses.y[v0 + q] + sy;
    }
    v.x = vx.data();
    v.y = vy.data();
  }
  return v;
}

} // namespace

bool particle_overlap(const Particles& p, std::size_t i, std::size_t j, double sx, double sy,
                      OverlapGeometry& g, OverlapScratch& s, double grow_i) {
  world_vertices(p, i, 0.0, 0.0, s.ax, s.ay);
  if (grow_i != 1.0) {
    for (std::size_t q = 0; q < s.ax.size(); ++q) {
      s.ax[q] = p.x[i] + grow_i * (s.ax[q] - p.x[i]);
      s.ay[q] = p.y[i] + grow_i * (s.ay[q] - p.y[i]);
    }
  }
  world_vertices(p, j, sx, sy, s.bx, s.by);
  return polygon_overlap(s.ax.data(), s.ay.data(), s.ax.size(), s.bx.data(), s.by.data(),
                         s.bx.size(), p.x[i] - p.x[j] - sx, p.y[i] - p.y[j] - sy, g, s);
}

bool wall_overlap(const Particles& p, std::size_t i, const Wall& w, OverlapGeometry& g,
                  OverlapScratch& s) {
  world_vertices(p, i, 0.0, 0.0, s.ax, s.ay);
  if (w.kind == Wall::Kind::Line) {
    return half_plane_overlap(s.ax.data(), s.ay.data(), s.ax.size(), w.x0, w.y0, w.x1, w.y1, g, s);
  }
  return segment_overlap(s.ax.data(), s.ay.data(), s.ax.size(), p.x[i], p.y[i], w, g, s);
}

template <class L, bool Periodic, bool Parallel> struct ForceKernel;

/// Tag for the polygon-scene kernel of law L.
template <class L> struct PolygonScene {};

template <class L, bool Periodic> struct ForceKernel<PolygonScene<L>, Periodic, false> {
  // The law at an overlap: area-based normal spring, the case's dashpot and tangential
  // model, forces at the overlap's centroid. (rxi, ryi), (rxj, ryj): contact point relative
  // to the centres. Returns the force on i and the torques on i and j.
  static void evaluate(const L& law, const OverlapGeometry& g, double l_c, double kn, double m_eff,
                       double rxi, double ryi, double rxj, double ryj, double dvx, double dvy,
                       double wi, double wj, double dt, double& shear, double& fx, double& fy,
                       double& ti, double& tj, contact::Tally& tally) {
    const double nx = g.nx, ny = g.ny;
    const double depth = g.area / g.chord; // m, equivalent depth (exact for flat faces)
    const double kn_lc = kn / l_c;
    const double stiffness = kn_lc * g.chord;
    double fn = kn_lc * g.area;
    tally.elastic_normal += 0.5 * fn * depth;
    // Velocity of i's material point at the contact relative to j's: v + w z x r.
    const double ux = dvx - wi * ryi + wj * ryj, uy = dvy + wi * rxi - wj * rxj;
    if constexpr (decltype(law.damping)::active) {
      const double vn = ux * nx + uy * ny;
      const double c = law.damping.coefficient(m_eff, stiffness);
      fn -= c * vn;
      tally.dissipated_normal += c * vn * vn * dt;
    }
    fx = fn * nx;
    fy = fn * ny;
    if constexpr (L::tangential_type::active) {
      const double vt = -ux * ny + uy * nx;
      const double ft = law.tangential.force(vt, fn, m_eff, dt, shear, tally.elastic_tangential,
                                             tally.dissipated_tangential);
      fx -= ft * ny;
      fy += ft * nx;
    }
    ti = rxi * fy - ryi * fx;
    tj = -(rxj * fy - ryj * fx);
  }

  using Result = System::ContactResult; // of one pair or wall entry, scattered afterwards

  // Pair entry e of particle i (`have_i`: vi is i's view already).
  static Result pair(System& s, const L& law, std::size_t i, std::uint32_t e, double kn, double dt,
                     bool& have_i, ShapeView& vi, OverlapScratch& sc, contact::Tally& tally) {
    const Particles& p = s.p_;
    NeighborList& nl = s.nl_; // a task writes its own entries' shear only
    const std::uint32_t j = nl.other[e];
    double sx = 0.0, sy = 0.0;
    if constexpr (Periodic) {
      sx = nl.shift_x(nl.image[e]);
      sy = nl.shift_y(nl.image[e]);
    }
    const double dx = p.x[i] - p.x[j] - sx, dy = p.y[i] - p.y[j] - sy;
    const double rsum = p.radius[i] + p.radius[j];
    const double r2 = dx * dx + dy * dy;
    Result out{0.0, 0.0, 0.0, 0.0, false};
    if (r2 < rsum * rsum) {
      if (p.shape[i] != ShapeKind::Polygon && p.shape[j] != ShapeKind::Polygon) {
        const double r = std::sqrt(r2), nx = dx / r, ny = dy / r;
        law.evaluate(nx, ny, rsum - r, p.radius[i] * p.radius[j] / rsum, nl.m_eff[e], p.radius[i],
                     p.radius[j], p.vx[i] - p.vx[j], p.vy[i] - p.vy[j], p.omega[i], p.omega[j], dt,
                     nl.shear[e], out.fx, out.fy, out.ti, out.tj, tally);
        out.touching = true;
      } else {
        if (!have_i) {
          vi = particle_view(p, s.poses_, i, 0.0, 0.0, sc.ax, sc.ay, sc.anx, sc.any);
          have_i = true;
        }
        const ShapeView vj = particle_view(p, s.poses_, j, sx, sy, sc.bx, sc.by, sc.bnx, sc.bny);
        OverlapGeometry g;
        if (polygon_overlap(vi, vj, dx, dy, g, sc, &nl.apart_edge[e])) {
          evaluate(law, g, rsum, kn, nl.m_eff[e], g.px - p.x[i], g.py - p.y[i], g.px - p.x[j] - sx,
                   g.py - p.y[j] - sy, p.vx[i] - p.vx[j], p.vy[i] - p.vy[j], p.omega[i], p.omega[j],
                   dt, nl.shear[e], out.fx, out.fy, out.ti, out.tj, tally);
          out.touching = true;
        }
      }
    }
    if (!out.touching) {
      tally.dissipated_tangential += law.released(nl.shear[e]);
      nl.shear[e] = 0.0;
    }
    return out;
  }

  static Result wall(System& s, const L& law, std::size_t k, double kn, double dt,
                     OverlapScratch& sc, contact::Tally& tally) {
    const Particles& p = s.p_;
    NeighborList& nl = s.nl_; // a task writes its own entries' shear only
    const std::uint32_t i = nl.wall_particle[k];
    const Wall& w = s.walls_[nl.wall_index[k]];
    double d, nx, ny;
    w.closest(p.x[i], p.y[i], d, nx, ny);
    const double ri = p.radius[i];
    Result out{0.0, 0.0, 0.0, 0.0, false};
    if (d < ri) {
      if (p.shape[i] != ShapeKind::Polygon) {
        law.evaluate(nx, ny, ri - d, ri, p.mass[i], ri, 0.0, p.vx[i], p.vy[i], p.omega[i], 0.0, dt,
                     nl.wall_shear[k], out.fx, out.fy, out.ti, out.tj, tally);
        out.touching = true;
      } else {
        OverlapGeometry g;
        if (wall_overlap(p, i, w, g, sc)) {
          evaluate(law, g, 2.0 * ri, kn, p.mass[i], g.px - p.x[i], g.py - p.y[i], 0.0, 0.0, p.vx[i],
                   p.vy[i], p.omega[i], 0.0, dt, nl.wall_shear[k], out.fx, out.fy, out.ti, out.tj,
                   tally);
          out.touching = true;
        }
      }
    }
    if (!out.touching) {
      tally.dissipated_tangential += law.released(nl.wall_shear[k]);
      nl.wall_shear[k] = 0.0;
    }
    return out;
  }

  // Called by every thread of the step's team (or by one thread outside a parallel region):
  // the contacts are computed in chunks of kChunk particles (or wall entries), dealt to the
  // threads dynamically, each chunk with its own energy tally; then one thread adds the forces
  // in entry order (and System::combine_contact_sums the tallies in chunk order). The chunks depend
  // on N alone, so forces and ledger are the same for any thread count (and the forces those of one
  // loop over the entries).
  static void run(System& s) {
    Particles& p = s.p_;
    const NeighborList& nl = s.nl_;
    const L law = contact::make_law<L>(s.law_);
    const double kn = s.law_.kn;
    const std::size_t n = p.size();
    const double dt = s.force_dt_;
    const double gx = s.settings_.gravity_x, gy = s.settings_.gravity_y;
    constexpr std::size_t kChunk = 64; // ~200 contacts: ~40 us of work, a deal costs ~0.1 us
    std::vector<Result>& pairs = s.pair_results_;
    std::vector<Result>& walls = s.wall_results_;
    std::vector<System::BlockSums>& sums = s.chunk_sums_;
    const std::size_t pair_chunks = (n + kChunk - 1) / kChunk;
    const std::size_t wall_chunks = (nl.wall_particle.size() + kChunk - 1) / kChunk;
    s.poses_.update(p);
#pragma omp single
    {
      pairs.resize(nl.other.size());
      walls.resize(nl.wall_particle.size());
      sums.assign(pair_chunks + wall_chunks, System::BlockSums{});
    }
    const long chunks = static_cast<long>(pair_chunks + wall_chunks);
    // Each thread's own buffers, on its stack (a thread_local scratch scaled to 1.1x, not 1.6x).
    OverlapScratch sc;
#pragma omp for schedule(dynamic, 1)
    for (long cl = 0; cl < chunks; ++cl) {
      const auto c = static_cast<std::size_t>(cl);
      contact::Tally tally;
      if (c < pair_chunks) {
        for (std::size_t i = c * kChunk; i < std::min(n, (c + 1) * kChunk); ++i) {
          bool have_i = false;
          ShapeView vi;
          for (std::uint32_t e = nl.offset[i]; e < nl.offset[i + 1]; ++e) {
            pairs[e] = pair(s, law, i, e, kn, dt, have_i, vi, sc, tally);
          }
        }
      } else {
        const std::size_t w0 = (c - pair_chunks) * kChunk;
        for (std::size_t k = w0; k < std::min(walls.size(), w0 + kChunk); ++k) {
          walls[k] = wall(s, law, k, kn, dt, sc, tally);
        }
      }
      System::BlockSums& sum = sums[c];
      sum.en = tally.elastic_normal;
      sum.et = tally.elastic_tangential;
      sum.dn = tally.dissipated_normal;
      sum.dtg = tally.dissipated_tangential;
      sum.dr = tally.dissipated_rolling;
    }
#pragma omp single
    scatter(s, gx, gy);
  }

  // The forces: gravity and the external force, then each entry's contact in entry order.
  // (The chunks' energy figures go to the ledger in System::combine_contact_sums.)
  static void scatter(System& s, double gx, double gy) {
    Particles& p = s.p_;
    const NeighborList& nl = s.nl_;
    const std::size_t n = p.size();
    const std::vector<Result>& pairs = s.pair_results_;
    const std::vector<Result>& walls = s.wall_results_;
    for (std::size_t i = 0; i < n; ++i) {
      p.fx[i] = p.mass[i] * gx;
      p.fy[i] = p.mass[i] * gy;
      p.torque[i] = 0.0;
      if (!p.fx_ext.empty()) {
        p.fx[i] += p.fx_ext[i];
        p.fy[i] += p.fy_ext[i];
      }
    }
    for (std::size_t i = 0; i < n; ++i) {
      for (std::uint32_t e = nl.offset[i]; e < nl.offset[i + 1]; ++e) {
        const Result& r = pairs[e];
        if (r.touching) {
          const std::uint32_t j = nl.other[e];
          p.fx[i] += r.fx;
          p.fy[i] += r.fy;
          p.torque[i] += r.ti;
          p.fx[j] -= r.fx;
          p.fy[j] -= r.fy;
          p.torque[j] += r.tj;
        }
      }
    }
    for (std::size_t k = 0; k < walls.size(); ++k) {
      const Result& r = walls[k];
      if (r.touching) {
        const std::uint32_t i = nl.wall_particle[k];
        p.fx[i] += r.fx;
        p.fy[i] += r.fy;
        p.torque[i] += r.ti;
      }
    }
  }
};

PolygonKernelFn polygon_kernel(const System& s, bool periodic) {
  const ContactLaw& c = s.law();
  if (c.normal != NormalModel::Hooke) {
    throw InputError(std::string("normal = \"") + model_name(c.normal) +
                     "\" with polygons: polygon contacts use the area-based hooke spring "
                     "(normal = \"hooke\")");
  }
  if (c.rolling != RollingModel::None) {
    throw InputError(std::string("rolling = \"") + model_name(c.rolling) +
                     "\" with polygons: polygons resist rolling by their shape; use rolling = "
                     "\"none\"");
  }
  // One compiled kernel per damping and tangential model (and periodic or not).
  return contact::with_running_damping(c, [&]<class D>(std::type_identity<D>) {
    return contact::with_tangential(c, [&]<class T>(std::type_identity<T>) -> PolygonKernelFn {
      using L = contact::Law<contact::NormalHooke, D, T, contact::RollingNone>;
      return periodic ? &ForceKernel<PolygonScene<L>, true, false>::run
                      : &ForceKernel<PolygonScene<L>, false, false>::run;
    });
  });
}

} // namespace dem
