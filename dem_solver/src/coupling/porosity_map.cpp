#include "dem/coupling/porosity_map.hpp"

#include "coupler/case_file.hpp"
#include "dem/coupling/overlap_area.hpp"
#include "dem/particles.hpp"
#include "dem/polygon.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace dem::coupling {

PorosityMethod parse_porosity_method(const std::string& s) {
  if (s == "centroid") {
    return PorosityMethod::Centroid;
  }
  if (s == "bounding_circle") {
    return PorosityMethod::BoundingCircle;
  }
  if (s == "exact") {
    return PorosityMethod::Exact;
  }
  throw std::invalid_argument("porosity map '" + s +
                              "' is not one of centroid, bounding_circle, exact");
}

ForceModel parse_force_model(const std::string& s) {
  if (s == "overlap") {
    return ForceModel::Overlap;
  }
  if (s == "centroid") {
    return ForceModel::Centroid;
  }
  if (s == "seepage") {
    return ForceModel::Seepage;
  }
  throw std::invalid_argument("fluid force '" + s + "' is not one of overlap, centre, seepage");
}

const char* to_string(PorosityMethod m) {
  switch (m) {
  case PorosityMethod::Centroid:
    return "centroid";
  case PorosityMethod::BoundingCircle:
    return "bounding_circle";
  case PorosityMethod::Exact:
    return "exact";
  }
  return "?";
}

const char* to_string(ForceModel m) {
  switch (m) {
  case ForceModel::Overlap:
    return "overlap";
  case ForceModel::Centroid:
    return "centroid";
  case ForceModel::Seepage:
    return "seepage";
  }
  return "?";
}

CouplingSettings read_coupling_settings(const coupler::Case& c) {
  // The schema has already checked choices and ranges (naming file, key and value).
  CouplingSettings s;
  s.porosity_map = parse_porosity_method(c.get_string("dem.coupling.porosity_map"));
  s.fluid_force = parse_force_model(c.get_string("dem.coupling.fluid_force"));
  s.porosity_floor = c.get_f64("dem.coupling.porosity_floor");
  s.seepage_porosity_limit = c.get_f64("dem.coupling.seepage_porosity_limit");
  s.test_drop_solid = c.get_bool("dem.coupling.test_drop_solid");
  s.test_drop_solid_window = c.get_i64("dem.coupling.test_drop_solid_window");
  return s;
}

double Shapes::area(std::size_t i) const {
  if (is_polygon(i)) {
    return polygon_area(vertex[i]);
  }
  return std::numbers::pi * radius[i] * radius[i];
}

Shapes shapes_of(const Particles& p) {
  Shapes s;
  s.x = p.x;
  s.y = p.y;
  s.radius = p.radius;
  if (!p.has_polygons()) {
    return s;
  }
  s.vertex.resize(p.size());
  for (std::size_t k = 0; k < p.size(); ++k) {
    const Polygon* poly = p.polygon_at(k);
    if (!poly) {
      continue;
    }
    // Body frame (centroid at the origin) to world: rotate by theta, shift to the centre.
    const double c = std::cos(p.theta[k]), sn = std::sin(p.theta[k]);
    auto& v = s.vertex[k];
    v.resize(2 * poly->n_vertices());
    for (std::size_t j = 0; j < poly->n_vertices(); ++j) {
      v[2 * j] = p.x[k] + c * poly->vx[j] - sn * poly->vy[j];
      v[2 * j + 1] = p.y[k] + sn * poly->vx[j] + c * poly->vy[j];
    }
  }
  return s;
}

namespace {

std::array<double, 6> triangle(const MeshLocator& loc, std::int32_t t) {
  return {loc.vx(t, 0), loc.vy(t, 0), loc.vx(t, 1), loc.vy(t, 1), loc.vx(t, 2), loc.vy(t, 2)};
}

// acos(d / r) of the edge lines one disc meets, for the walk near a vertex: the triangles on
// both sides of an interior edge share its line, and the angle from the other side is pi minus
// this one (d changes sign), so each line crossing the disc costs one acos, not two.
struct LineAngles {
  static constexpr int kMax = 48;
  std::int32_t from[kMax], to[kMax]; // the line of triangle `from`'s edge towards `to`
  double alpha[kMax];                // rad, acos(d / r) with `from`'s signed d
  int n = 0;
};

// acos(d / r) for edge k of triangle t (d its signed distance), from `cache` when the
// neighbour across that edge has computed it already.
double line_angle(const MeshLocator& loc, std::int32_t t, int k, double d, double r,
                  LineAngles* cache) {
  if (!cache) {
    return std::acos(std::clamp(d / r, -1.0, 1.0));
  }
  const std::int32_t nb = loc.neighbour(t, k);
  if (nb >= 0) {
    for (int i = 0; i < cache->n; ++i) {
      if (cache->from[i] == nb && cache->to[i] == t) {
        return std::numbers::pi - cache->alpha[i];
      }
    }
  }
  const double alpha = std::acos(std::clamp(d / r, -1.0, 1.0));
  if (nb >= 0 && cache->n < LineAngles::kMax) {
    cache->from[cache->n] = t, cache->to[cache->n] = nb;
    cache->alpha[cache->n++] = alpha;
  }
  return alpha;
}

// The exact area of the disc (x, y, r) inside triangle t, given the signed distances d[k] of the
// centre from the three edge lines (inward normals), by Green's theorem about the centre: the
// boundary of disc ∩ triangle is the edges' chords inside the disc (0.5 cross(p, q) each, no
// transcendental) and the circle's arcs inside the triangle (0.5 r^2 per radian). The circle
// inside edge line k is the arc centred on the normal's angle psi_k of half-width
// acos(-d_k / r): one acos per line that cuts the disc, the arcs intersected as angle
// intervals, where the wedge formula takes up to three atan2 per edge.
double disc_triangle_by_arcs(const MeshLocator& loc, std::int32_t t, double x, double y, double r,
                             const double* d, LineAngles* cache) {
  constexpr double two_pi = 2.0 * std::numbers::pi;
  const double* psi = loc.edge_angles(t);
  // The arcs inside every cut line so far, as intervals [lo, hi] of angle (a few: each
  // further arc, shifted by whole turns, can split one in two where the others wrap).
  double lo[8], hi[8];
  int n = 0;
  bool whole = true;
  for (int k = 0; k < 3; ++k) {
    if (d[k] >= r) {
      continue; // this line leaves the whole circle inside
    }
    const double h = std::numbers::pi - line_angle(loc, t, k, d[k], r, cache); // acos(-d/r)
    const double a = psi[k] - h, b = psi[k] + h;
    if (whole) {
      lo[0] = a, hi[0] = b, n = 1;
      whole = false;
      continue;
    }
    double nlo[8], nhi[8];
    int m = 0;
    for (int i = 0; i < n; ++i) {
      for (int shift = -2; shift <= 2; ++shift) {
        const double s = shift * two_pi;
        const double l = std::max(lo[i], a + s), u = std::min(hi[i], b + s);
        if (u > l && m < 8) {
          nlo[m] = l, nhi[m++] = u;
        }
      }
    }
    n = m;
    for (int i = 0; i < n; ++i) {
      lo[i] = nlo[i], hi[i] = nhi[i];
    }
  }
  double arc = 0.0;
  if (whole) {
    arc = two_pi;
  }
  for (int i = 0; i < n; ++i) {
    arc += hi[i] - lo[i];
  }
  // The chords: each edge's part inside the disc, counter-clockwise, relative to the centre.
  double chords = 0.0;
  for (int k = 0; k < 3; ++k) {
    if (d[k] >= r) {
      continue; // the edge line misses the disc
    }
    const int j = (k + 1) % 3;
    const double px = loc.vx(t, k) - x, py = loc.vy(t, k) - y;
    const double ex = loc.vx(t, j) - loc.vx(t, k), ey = loc.vy(t, j) - loc.vy(t, k);
    // |p + u e|^2 = r^2: the chord of the edge line, clipped to the edge u in [0, 1].
    const double a = ex * ex + ey * ey, b = px * ex + py * ey, c = px * px + py * py - r * r;
    const double disc = b * b - a * c;
    if (disc <= 0.0) {
      continue;
    }
    const double sq = std::sqrt(disc);
    const double u0 = std::max(0.0, (-b - sq) / a), u1 = std::min(1.0, (-b + sq) / a);
    if (u1 <= u0) {
      continue;
    }
    const double ax = px + u0 * ex, ay = py + u0 * ey, bx = px + u1 * ex, by = py + u1 * ey;
    chords += 0.5 * (ax * by - ay * bx);
  }
  return std::clamp(chords + 0.5 * r * r * arc, 0.0, std::numbers::pi * r * r);
}

// The exact area of the disc (x, y, r) inside triangle t. The triangle is the intersection of
// its three edge half-planes, so a disc that one edge line cuts while the other two lie at
// least r away on the inner side meets the triangle exactly as it meets that half-plane: a
// circular segment (one acos, one sqrt) instead of three wedge integrals with their atan2s.
// Most grain/triangle pairs on a mesh of triangles larger than the grains are of that kind
// (or wholly in, or wholly out); only a disc near a vertex takes the general formula.
double disc_triangle_piece(const MeshLocator& loc, std::int32_t t, double x, double y, double r,
                           LineAngles* cache = nullptr) {
  const double* line = loc.edge_lines(t);
  int cut = 0, k_cut[3] = {0, 0, 0};
  double d_cut[3] = {0.0, 0.0, 0.0}, d_all[3];
  bool centre_inside = true;
  for (int k = 0; k < 3; ++k) {
    const double d = line[3 * k] * x + line[3 * k + 1] * y + line[3 * k + 2];
    if (d <= -r) {
      return 0.0; // wholly beyond this edge's line
    }
    d_all[k] = d;
    if (d < r) {
      k_cut[cut] = k;
      d_cut[cut++] = d;
    }
    centre_inside = centre_inside && d >= 0.0;
  }
  const double disc = std::numbers::pi * r * r;
  // The part of the disc beyond cut line q when the centre is on its inner side (d >= 0), and
  // the part on the inner side when it is beyond (d < 0): r^2 acos(|d|/r) - |d| sqrt(r^2 - d^2).
  const auto segment = [&](int q) {
    const double d = d_cut[q], alpha = line_angle(loc, t, k_cut[q], d, r, cache);
    const double h = std::abs(d);
    return r * r * (d >= 0.0 ? alpha : std::numbers::pi - alpha) - h * std::sqrt(r * r - h * h);
  };
  if (cut == 0) {
    return disc;
  }
  if (cut == 1) {
    return std::clamp(d_cut[0] >= 0.0 ? disc - segment(0) : segment(0), 0.0, disc);
  }
  if (cut == 2 && centre_inside) {
    // Two lines cut the disc next to their common vertex V. The parts beyond them overlap only
    // in the disc's part of the angle vertically opposite the triangle's at V, which is empty
    // when the centre is inside, V is outside the disc and that angle is at most 90 degrees
    // (every point of the opposite angle is then at least |c - V| from the centre).
    const int v = k_cut[1] == k_cut[0] + 1 ? k_cut[1] : 0;
    const double vx = loc.vx(t, v), vy = loc.vy(t, v);
    const double ax = loc.vx(t, (v + 1) % 3) - vx, ay = loc.vy(t, (v + 1) % 3) - vy;
    const double bx = loc.vx(t, (v + 2) % 3) - vx, by = loc.vy(t, (v + 2) % 3) - vy;
    const double cx = x - vx, cy = y - vy;
    if (ax * bx + ay * by >= 0.0 && cx * cx + cy * cy >= r * r) {
      return std::clamp(disc - segment(0) - segment(1), 0.0, disc);
    }
  }
  // Near a vertex: a disc outside the triangle may still be within r of two edge lines; it
  // reaches the triangle only if an edge segment comes closer than r.
  if (!centre_inside) {
    bool reaches = false;
    for (int k = 0; k < 3 && !reaches; ++k) {
      const int j = (k + 1) % 3;
      const double ax = loc.vx(t, k), ay = loc.vy(t, k);
      const double ex = loc.vx(t, j) - ax, ey = loc.vy(t, j) - ay;
      const double u = std::clamp(((x - ax) * ex + (y - ay) * ey) / (ex * ex + ey * ey), 0.0, 1.0);
      const double dx = ax + u * ex - x, dy = ay + u * ey - y;
      reaches = dx * dx + dy * dy < r * r;
    }
    if (!reaches) {
      return 0.0;
    }
  }
  return disc_triangle_by_arcs(loc, t, x, y, r, d_all, cache);
}

// The cut edge of a disc in its centre triangle t: -1 when the disc lies inside t, the edge
// when exactly one edge line cuts it (the others at least r away, inner side), -2 otherwise.
int single_cut_edge(const MeshLocator& loc, std::int32_t t, double x, double y, double r) {
  const double* line = loc.edge_lines(t);
  int edge = -1;
  for (int k = 0; k < 3; ++k) {
    const double d = line[3 * k] * x + line[3 * k + 1] * y + line[3 * k + 2];
    if (d < r) {
      if (edge != -1) {
        return -2;
      }
      edge = k;
    }
  }
  return edge;
}

// A disc near an interior mesh node V that stays inside V's fan (every fan triangle's edge
// opposite V at least r from the centre): its pieces are the disc cut by the fan's rays from
// V, each the disc's polar area about V between two rays. With u, w the centre's offset from V
// across and along a ray, s = sqrt(r^2 - u^2), the area swept by the ray has the antiderivative
//   V inside the disc:  r^2 psi / 2 + K,  K = (u w + u s + r^2 asin(u / r)) / 2,
//   V outside it:       J = u s + r^2 atan2(u, s)   (the chord's two ends, rays that hit it),
// psi the ray's angle. A piece is then (inside) r^2 / 2 times its angle at V, fixed by the mesh,
// plus the difference of its two rays' K, or (outside) the difference of their J, with a whole
// disc added where the wedge holds the direction straight away from the disc (J runs from
// -pi r^2 / 2 to pi r^2 / 2 once round). One asin or atan2 per ray where the walk takes each
// of the 3-8 triangles through the general formula; the pieces sum to the disc to round-off
// (the K or J cancel in pairs). Inside only for V within 0.9 r of the centre (asin well
// conditioned); returns -1 (nothing appended) where it does not apply.
constexpr double kFanInside = 0.9;

double fan_pieces(const MeshLocator& loc, std::int32_t t, double x, double y, double r,
                  std::vector<std::int32_t>* tri, std::vector<double>* area) {
  int kv = 0;
  double c2 = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    const double dx = x - loc.vx(t, k), dy = y - loc.vy(t, k);
    if (dx * dx + dy * dy < c2) {
      c2 = dx * dx + dy * dy, kv = k;
    }
  }
  const double r2 = r * r;
  const bool inside = c2 < kFanInside * kFanInside * r2;
  if (!inside && !(c2 > r2)) {
    return -1.0; // V close to the circle: the walk
  }
  const std::int32_t v = loc.node(t, kv);
  const std::uint32_t b = loc.fan_begin(v), e = loc.fan_end(v);
  if (b == e) {
    return -1.0; // a node on the mesh boundary
  }
  for (std::uint32_t i = b; i < e; ++i) {
    const double* line = loc.edge_lines(loc.fan_triangle(i)) + 3 * ((loc.fan_slot(i) + 1) % 3);
    if (line[0] * x + line[1] * y + line[2] < r) {
      return -1.0; // the disc reaches past the fan
    }
  }
  const double px = x - loc.vx(t, kv), py = y - loc.vy(t, kv);
  const double disc = std::numbers::pi * r2, half = 0.5 * disc;
  struct Ray {
    double u, f; // the centre's offset across the ray (m); K or J (m^2)
  };
  const auto ray = [&](std::uint32_t i) {
    const double ex = loc.fan_ray_x(i), ey = loc.fan_ray_y(i);
    const double u = px * ey - py * ex, w = px * ex + py * ey;
    if (inside) {
      const double sq = std::sqrt((r - u) * (r + u)); // |u| <= 0.9 r
      return Ray{u, 0.5 * (u * w + u * sq + r2 * std::asin(u / r))};
    }
    if (w > 0.0 && std::abs(u) < r) { // the ray crosses the disc
      const double sq = std::sqrt((r - u) * (r + u));
      return Ray{u, u * sq + r2 * std::atan2(u, sq)};
    }
    return Ray{u, u > 0.0 ? half : -half}; // past the disc on one side or the other
  };
  const Ray first = ray(b);
  Ray prev = first;
  double sum = 0.0;
  for (std::uint32_t i = b; i < e; ++i) {
    const Ray next = i + 1 < e ? ray(i + 1) : first;
    double a;
    if (inside) {
      a = 0.5 * r2 * loc.fan_angle(i) + (next.f - prev.f);
    } else { // the wedge holds the direction away from the disc: J starts its turn again
      a = (next.f - prev.f) + (prev.u > 0.0 && next.u <= 0.0 ? disc : 0.0);
    }
    a = std::clamp(a, 0.0, disc);
    prev = next;
    if (a > 0.0) {
      sum += a;
      if (tri) {
        tri->push_back(loc.fan_triangle(i)), area->push_back(a);
      }
    }
  }
  return sum;
}

// Appends particle i's exact pieces (triangle, area > 0) to tri/area; returns their sum.
// `centre` is the triangle holding the centre (-1 unknown or off the mesh).
double exact_pieces(const Shapes& s, std::size_t i, const MeshLocator& loc, std::int32_t centre,
                    std::vector<std::int32_t>& cand, std::vector<std::int32_t>* tri,
                    std::vector<double>* area) {
  double sum = 0.0;
  // A grain small against the mesh is inside its centre triangle or crosses one edge into the
  // neighbour there: those one or two pieces, found by walking instead of a bucket search,
  // are the same numbers the search below would give (disc_triangle_piece either way).
  if (!s.is_polygon(i) && centre >= 0) {
    const double x = s.x[i], y = s.y[i], r = s.radius[i];
    const int edge = single_cut_edge(loc, centre, x, y, r);
    const std::int32_t other = edge >= 0 ? loc.neighbour(centre, edge) : -1;
    if (edge == -1 || (other >= 0 && single_cut_edge(loc, other, x, y, r) >= 0)) {
      // The one line cuts the disc into a segment and the rest: one acos for both pieces (the
      // neighbour's own edge line is the same line, so its piece is the complement).
      const double disc = std::numbers::pi * r * r;
      double a = disc, b = 0.0;
      if (edge >= 0) {
        const double* line = loc.edge_lines(centre) + 3 * edge;
        const double d = line[0] * x + line[1] * y + line[2];
        const double h = std::abs(d);
        const double seg = r * r * std::acos(h / r) - h * std::sqrt(r * r - h * h);
        a = std::clamp(d >= 0.0 ? disc - seg : seg, 0.0, disc);
        b = std::clamp(d >= 0.0 ? seg : disc - seg, 0.0, disc);
      }
      for (const auto& [t, v] : {std::pair{centre, a}, std::pair{other, b}}) {
        if (v > 0.0) {
          sum += v;
          if (tri) {
            tri->push_back(t), area->push_back(v);
          }
        }
      }
      return sum;
    }
    if (const double in_fan = fan_pieces(loc, centre, x, y, r, tri, area); in_fan >= 0.0) {
      return in_fan;
    }
    // Near a vertex: the triangles the disc reaches, walked across the edges it crosses. A
    // straight line from the centre to any point of the disc on the mesh crosses only such
    // edges, so the walk finds them all unless the disc meets the mesh boundary (a slit or a
    // hole narrower than the disc could hide mesh beyond it): then the bucket search below.
    std::int32_t seen[24];
    int n_seen = 0, head = 0;
    LineAngles angles;
    bool complete = true;
    seen[n_seen++] = centre;
    const std::size_t first = tri ? tri->size() : 0;
    while (head < n_seen && complete) {
      const std::int32_t t = seen[head++];
      const double a = disc_triangle_piece(loc, t, x, y, r, &angles);
      if (a > 0.0) {
        sum += a;
        if (tri) {
          tri->push_back(t), area->push_back(a);
        }
      }
      for (int k = 0; k < 3 && complete; ++k) {
        const int j = (k + 1) % 3;
        const double ax = loc.vx(t, k), ay = loc.vy(t, k);
        const double ex = loc.vx(t, j) - ax, ey = loc.vy(t, j) - ay;
        const double u =
            std::clamp(((x - ax) * ex + (y - ay) * ey) / (ex * ex + ey * ey), 0.0, 1.0);
        const double dx = ax + u * ex - x, dy = ay + u * ey - y;
        if (dx * dx + dy * dy >= r * r) {
          continue; // the disc does not cross this edge
        }
        const std::int32_t n = loc.neighbour(t, k);
        if (n < 0 || n_seen == 24) {
          complete = false;
          break;
        }
        if (std::find(seen, seen + n_seen, n) == seen + n_seen) {
          seen[n_seen++] = n;
        }
      }
    }
    if (complete) {
      return sum;
    }
    sum = 0.0;
    if (tri) {
      tri->resize(first), area->resize(first);
    }
  }
  if (s.is_polygon(i)) {
    const auto& v = s.vertex[i];
    double x0 = v[0], x1 = v[0], y0 = v[1], y1 = v[1];
    for (std::size_t k = 2; k + 1 < v.size(); k += 2) {
      x0 = std::min(x0, v[k]), x1 = std::max(x1, v[k]);
      y0 = std::min(y0, v[k + 1]), y1 = std::max(y1, v[k + 1]);
    }
    loc.candidates_in_box(x0, y0, x1, y1, cand);
    for (const std::int32_t t : cand) {
      const double a = polygon_triangle_area(v, triangle(loc, t));
      if (a > 0.0) {
        sum += a;
        if (tri) {
          tri->push_back(t), area->push_back(a);
        }
      }
    }
    return sum;
  }
  const double x = s.x[i], y = s.y[i], r = s.radius[i];
  loc.candidates_in_box(x - r, y - r, x + r, y + r, cand);
  for (const std::int32_t t : cand) {
    const double a = disc_triangle_piece(loc, t, x, y, r);
    if (a > 0.0) {
      sum += a;
      if (tri) {
        tri->push_back(t), area->push_back(a);
      }
    }
  }
  return sum;
}

// True when the bounding disc of particle i lies inside triangle t (every edge at least r
// away, inner side): then the whole particle is inside the mesh, with no clipping needed.
bool bounding_disc_inside(const Shapes& s, std::size_t i, const MeshLocator& loc, std::int32_t t) {
  if (t < 0) {
    return false;
  }
  for (int k = 0; k < 3; ++k) {
    const int j = (k + 1) % 3;
    const double ex = loc.vx(t, j) - loc.vx(t, k), ey = loc.vy(t, j) - loc.vy(t, k);
    const double side = ex * (s.y[i] - loc.vy(t, k)) - ey * (s.x[i] - loc.vx(t, k));
    if (side < s.radius[i] * std::hypot(ex, ey)) {
      return false;
    }
  }
  return true;
}

} // namespace

double exact_area_in_mesh(const Shapes& s, std::size_t i, const MeshLocator& loc,
                          std::vector<std::int32_t>& scratch) {
  return exact_pieces(s, i, loc, loc.locate(s.x[i], s.y[i]), scratch, nullptr, nullptr);
}

namespace {

// One block's pieces, in particle order: the map's (tri/area, CSR by n_map) and the exact ones
// the checks need besides (xtri/xarea, CSR by n_extra).
struct BlockPieces {
  std::vector<std::int32_t> tri, xtri;
  std::vector<double> area, xarea;
  std::vector<std::uint32_t> n_map, n_extra;
};

// Fixed blocks, whatever the thread count: each block is mapped alone and the pieces are summed
// afterwards in particle order, so the map is bitwise the same on any number of threads.
constexpr std::size_t kBlock = 512;

void map_block(const Shapes& s, const MeshLocator& loc, const CouplingSettings& cfg,
               std::size_t begin, std::size_t end, std::vector<std::int32_t>& centre_tri,
               BlockPieces& out) {
  std::vector<std::int32_t> cand;
  out.n_map.assign(end - begin, 0);
  out.tri.reserve(3 * (end - begin)); // about two pieces per grain on the bench mesh
  out.area.reserve(3 * (end - begin));
  out.n_extra.assign(end - begin, 0);
  // The exact solid, whatever the method: the checks' truth.
  auto add_exact = [&](std::size_t i) {
    const std::size_t first = out.xtri.size();
    if (bounding_disc_inside(s, i, loc, centre_tri[i])) { // cheap: no clipping needed
      out.xtri.push_back(centre_tri[i]);
      out.xarea.push_back(s.area(i));
    } else {
      exact_pieces(s, i, loc, centre_tri[i], cand, &out.xtri, &out.xarea);
    }
    out.n_extra[i - begin] = static_cast<std::uint32_t>(out.xtri.size() - first);
  };
  for (std::size_t i = begin; i < end; ++i) {
    centre_tri[i] =
        i < s.hint.size() ? loc.locate_from(s.hint[i], s.x[i], s.y[i]) : loc.locate(s.x[i], s.y[i]);
    const std::size_t first = out.tri.size();
    switch (cfg.porosity_map) {
    case PorosityMethod::Centroid:
      if (centre_tri[i] >= 0) {
        out.tri.push_back(centre_tri[i]);
        out.area.push_back(s.area(i));
      }
      add_exact(i);
      break;
    case PorosityMethod::BoundingCircle:
      // A disc is its own bounding circle: its exact pieces, found by the walk.
      if (!s.is_polygon(i)) {
        exact_pieces(s, i, loc, centre_tri[i], cand, &out.tri, &out.area);
        break;
      }
      // The bounding circle as if it were a disc particle.
      loc.candidates_in_box(s.x[i] - s.radius[i], s.y[i] - s.radius[i], s.x[i] + s.radius[i],
                            s.y[i] + s.radius[i], cand);
      for (const std::int32_t t : cand) {
        const double a = disc_triangle_piece(loc, t, s.x[i], s.y[i], s.radius[i]);
        if (a > 0.0) {
          out.tri.push_back(t), out.area.push_back(a);
        }
      }
      if (s.is_polygon(i)) {
        add_exact(i);
      }
      break;
    case PorosityMethod::Exact:
      exact_pieces(s, i, loc, centre_tri[i], cand, &out.tri, &out.area);
      break;
    }
    out.n_map[i - begin] = static_cast<std::uint32_t>(out.tri.size() - first);
  }
}

} // namespace

PorosityMap map_porosity(const Shapes& s, const MeshLocator& loc, const std::vector<double>& areas,
                         const CouplingSettings& cfg) {
  const std::size_t nt = areas.size(), np = s.size();
  PorosityMap m;
  m.solid.assign(nt, 0.0);
  m.part_start.assign(np + 1, 0);
  m.centre_tri.assign(np, -1);
  // 1. The geometry, block by block (the costly part, threaded).
  const std::size_t n_blocks = (np + kBlock - 1) / kBlock;
  std::vector<BlockPieces> blocks(n_blocks);
  const int threads = std::max(1, cfg.threads);
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads) if (threads > 1 && n_blocks > 1)
  for (std::size_t b = 0; b < n_blocks; ++b) {
    map_block(s, loc, cfg, b * kBlock, std::min(np, (b + 1) * kBlock), m.centre_tri, blocks[b]);
  }
  // 2. The sums, in particle order (serial: a few adds per piece).
  std::size_t n_pieces = 0;
  for (const auto& blk : blocks) {
    n_pieces += blk.tri.size();
  }
  m.part_tri.reserve(n_pieces);
  m.part_area.reserve(n_pieces);
  std::vector<double> exact_solid(nt, 0.0);
  // A disc's own pieces are exact under both exact and bounding_circle.
  const bool map_is_exact_for_discs = cfg.porosity_map == PorosityMethod::Exact ||
                                      cfg.porosity_map == PorosityMethod::BoundingCircle;
  for (std::size_t b = 0; b < n_blocks; ++b) {
    const BlockPieces& blk = blocks[b];
    std::size_t k_map = 0, k_extra = 0;
    for (std::size_t i = b * kBlock, j = 0; j < blk.n_map.size(); ++i, ++j) {
      for (std::uint32_t q = 0; q < blk.n_extra[j]; ++q, ++k_extra) {
        exact_solid[static_cast<std::size_t>(blk.xtri[k_extra])] += blk.xarea[k_extra];
        m.particle_area_in_mesh += blk.xarea[k_extra];
      }
      if (blk.n_map[j] == 0) {
        ++m.n_outside;
      }
      const bool exact_own =
          map_is_exact_for_discs &&
          !(cfg.porosity_map == PorosityMethod::BoundingCircle && s.is_polygon(i));
      for (std::uint32_t q = 0; q < blk.n_map[j]; ++q, ++k_map) {
        const auto t = static_cast<std::size_t>(blk.tri[k_map]);
        const double a = blk.area[k_map];
        m.part_tri.push_back(blk.tri[k_map]);
        m.part_area.push_back(a);
        m.solid[t] += a;
        if (exact_own) {
          exact_solid[t] += a;
          m.particle_area_in_mesh += a;
        }
      }
      m.part_start[i + 1] = static_cast<std::uint32_t>(m.part_tri.size());
    }
  }
  std::vector<double> solid = m.solid;
  if (cfg.test_drop_solid && nt > 0) {
    *std::max_element(solid.begin(), solid.end()) = 0.0;
  }
  // Overfilled triangles (particle overlaps, or grains large against the mesh) keep
  // (1 - floor) A_e; what is lost is counted. The solid_volume check's reference clamps the exact
  // solid the same way, so contact overlaps pass and a cheap map's overfilling shows.
  m.porosity.resize(nt);
  m.share.assign(nt, 1.0);
  const double floor = std::clamp(cfg.porosity_floor, 0.0, 1.0);
  for (std::size_t t = 0; t < nt; ++t) {
    double phi = 1.0 - solid[t] / areas[t];
    if (phi < floor) {
      phi = floor;
      ++m.n_clamped;
    }
    m.porosity[t] = std::min(phi, 1.0);
    const double kept = (1.0 - m.porosity[t]) * areas[t];
    if (m.solid[t] > 0.0) {
      m.share[t] = kept / m.solid[t];
    }
    m.clamped_area += std::max(0.0, solid[t] - kept);
    m.mapped_area += kept;
    m.exact_kept_area += std::min(exact_solid[t], (1.0 - floor) * areas[t]);
  }
  return m;
}

std::vector<std::array<double, 2>> pressure_gradients(const coupler::CouplingMesh& mesh,
                                                      const std::vector<double>& p) {
  std::vector<std::array<double, 2>> g(mesh.n_triangles());
  for (std::size_t e = 0; e < g.size(); ++e) {
    const auto* t = &mesh.triangles[3 * e];
    const double x0 = mesh.xy[2 * t[0]], y0 = mesh.xy[2 * t[0] + 1];
    const double a = mesh.xy[2 * t[1]] - x0, b = mesh.xy[2 * t[1] + 1] - y0;
    const double c = mesh.xy[2 * t[2]] - x0, d = mesh.xy[2 * t[2] + 1] - y0;
    const double r1 = p[t[1]] - p[t[0]], r2 = p[t[2]] - p[t[0]];
    const double det = a * d - b * c;
    g[e] = {(r1 * d - b * r2) / det, (a * r2 - c * r1) / det};
  }
  return g;
}

std::array<double, 2> fluid_forces(const Shapes& s, const PorosityMap& map,
                                   const std::vector<std::array<double, 2>>& grad, double thickness,
                                   ForceModel model, double seepage_limit, std::vector<double>& fx,
                                   std::vector<double>& fy, std::int64_t* n_outside, int threads) {
  const std::size_t np = s.size();
  fx.assign(np, 0.0);
  fy.assign(np, 0.0);
  std::array<double, 2> sum{0.0, 0.0};
  std::int64_t outside = 0;
  const int nthreads = std::max(1, threads);
#pragma omp parallel for schedule(static) num_threads(nthreads) if (nthreads > 1) \
    reduction(+ : outside)
  for (std::size_t i = 0; i < np; ++i) {
    double f0 = 0.0, f1 = 0.0;
    if (model == ForceModel::Centroid) {
      const std::int32_t e = map.centre_tri[i];
      if (e < 0) {
        ++outside;
        continue;
      }
      const double v = thickness * s.area(i);
      f0 = -v * grad[e][0];
      f1 = -v * grad[e][1];
    } else {
      if (map.part_start[i] == map.part_start[i + 1]) {
        ++outside;
        continue;
      }
      for (std::uint32_t k = map.part_start[i]; k < map.part_start[i + 1]; ++k) {
        const auto e = static_cast<std::size_t>(map.part_tri[k]);
        double v = thickness * map.part_area[k] * map.share[e];
        if (model == ForceModel::Seepage) {
          if (!(map.porosity[e] < 1.0)) {
            continue; // nothing kept in this triangle (test hook): no force either
          }
          v *= seepage_factor(map.porosity[e], seepage_limit);
        }
        f0 -= v * grad[e][0];
        f1 -= v * grad[e][1];
      }
    }
    fx[i] = f0;
    fy[i] = f1;
  }
  // In particle order, whatever the thread count (a particle with no force adds zeros).
  for (std::size_t i = 0; i < np; ++i) {
    sum[0] += fx[i];
    sum[1] += fy[i];
  }
  if (n_outside) {
    *n_outside = outside;
  }
  return sum;
}

} // namespace dem::coupling
