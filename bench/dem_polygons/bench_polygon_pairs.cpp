// Polygon-polygon collision per pair, side by side with Box2D 2.4 (b2CollidePolygons) on the
// same pairs: regular n-gons (n = 4..8, Box2D's limit) of circumradius 1 (in metres here:
// Box2D's tolerances assume shapes of 0.1-10 m and weld a 1 mm polygon's vertices; our clipping
// has no length scale, so its cost is the same at any size), random
// orientations, the second placed at a random direction and a distance where the two overlap
// by up to 1 % of the radius (the contacts a dense packing holds), or just apart. Each is timed
// over the same list of pairs, repeated, on one thread:
//   ours:  dem::polygon_overlap on the two shapes' world views (the overlap polygon by convex
//          clipping, its area, centroid and chord: what the area-based force needs), plus
//          placing the vertices and edge normals in the world (what the kernel does once per
//          grain and step, done here for both shapes of every pair);
//   Box2D: b2CollidePolygons (separating axis, reference face, clipping: a manifold of up to
//          two points with separations) from the shapes and their transforms.
// Prints ns per pair for both, their ratio, and how often the two agree that a pair touches.
//
// Usage: bench_polygon_pairs [pairs] [repeats] [vertices]   defaults 20000 20 6

#include "dem/polygon_contact.hpp"

#include <box2d/box2d.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <random>
#include <vector>

namespace {

struct Pair {
  double ax, ay, aa, bx, by, ba; // centres (m) and angles (rad)
};

} // namespace

int main(int argc, char** argv) {
  const int n_pairs = argc > 1 ? std::atoi(argv[1]) : 20000;
  const int repeats = argc > 2 ? std::atoi(argv[2]) : 20;
  const int nv = argc > 3 ? std::atoi(argv[3]) : 6;
  if (n_pairs < 1 || repeats < 1 || nv < 3 || nv > b2_maxPolygonVertices) {
    std::fprintf(stderr, "bench_polygon_pairs: pairs >= 1, repeats >= 1, 3 <= vertices <= %d\n",
                 b2_maxPolygonVertices);
    return 2;
  }
  const double r = 1.0; // m, circumradius (see above)
  const double pi = std::numbers::pi;
  // Local vertices, counter-clockwise.
  std::vector<double> lx(nv), ly(nv);
  std::vector<b2Vec2> pts(nv);
  for (int k = 0; k < nv; ++k) {
    lx[k] = r * std::cos(2.0 * pi * k / nv);
    ly[k] = r * std::sin(2.0 * pi * k / nv);
    pts[k].Set(static_cast<float>(lx[k]), static_cast<float>(ly[k]));
  }
  b2PolygonShape shape;
  shape.Set(pts.data(), nv);
  shape.m_radius = 0.0f; // no skin: touching means the solids overlap, as ours

  // Pairs: the distance that puts them at first touch along the chosen direction is found by
  // bisection on our overlap test, then moved in by up to 1 % of r (most) or out (a tenth).
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Pair> pairs(static_cast<std::size_t>(n_pairs));
  dem::OverlapGeometry g;
  dem::OverlapScratch s;
  // Body-frame unit inward normals of the edges (edge k runs from vertex k - 1 to k).
  std::vector<double> lnx(nv), lny(nv);
  for (int k = 0, l = nv - 1; k < nv; l = k++) {
    const double ex = lx[k] - lx[l], ey = ly[k] - ly[l], e = std::hypot(ex, ey);
    lnx[k] = -ey / e;
    lny[k] = ex / e;
  }
  const double edge = 2.0 * r * std::sin(pi / nv), inner = r * std::cos(pi / nv);
  std::vector<double> ax(nv), ay(nv), anx(nv), any(nv), bx(nv), by(nv), bnx(nv), bny(nv);
  // What the kernel does once per grain and step (PolygonPoses): vertices and normals rotated.
  const auto place = [&](double cx, double cy, double a, std::vector<double>& wx,
                         std::vector<double>& wy, std::vector<double>& wnx,
                         std::vector<double>& wny) {
    const double c = std::cos(a), sn = std::sin(a);
    for (int k = 0; k < nv; ++k) {
      wx[k] = cx + c * lx[k] - sn * ly[k];
      wy[k] = cy + sn * lx[k] + c * ly[k];
      wnx[k] = c * lnx[k] - sn * lny[k];
      wny[k] = sn * lnx[k] + c * lny[k];
    }
    return dem::ShapeView{
        wx.data(), wy.data(), wnx.data(), wny.data(), static_cast<std::size_t>(nv),
        cx,        cy,        r,          edge,       inner};
  };
  const auto overlaps = [&](const Pair& q) {
    const dem::ShapeView a = place(q.ax, q.ay, q.aa, ax, ay, anx, any);
    const dem::ShapeView b = place(q.bx, q.by, q.ba, bx, by, bnx, bny);
    return dem::polygon_overlap(a, b, q.ax - q.bx, q.ay - q.by, g, s);
  };
  for (auto& q : pairs) {
    q.ax = q.ay = 0.0;
    q.aa = 2.0 * pi * u(rng);
    q.ba = 2.0 * pi * u(rng);
    const double dir = 2.0 * pi * u(rng);
    double lo = 0.5 * r, hi = 2.0 * r; // overlapping at lo, apart at hi
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      q.bx = mid * std::cos(dir), q.by = mid * std::sin(dir);
      (overlaps(q) ? lo : hi) = mid;
    }
    const double d = lo + (u(rng) < 0.9 ? -0.01 * r * u(rng) : 0.01 * r * u(rng));
    q.bx = d * std::cos(dir), q.by = d * std::sin(dir);
  }

  using Clock = std::chrono::steady_clock;
  long ours_touch = 0, box_touch = 0, agree = 0;
  double sink = 0.0; // keeps the results alive
  auto t0 = Clock::now();
  for (int rep = 0; rep < repeats; ++rep) {
    for (const auto& q : pairs) {
      if (overlaps(q)) {
        sink += g.area + g.px;
        ours_touch += rep == 0;
      }
    }
  }
  const double ours = std::chrono::duration<double>(Clock::now() - t0).count();
  std::vector<char> ours_flag(pairs.size());
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    ours_flag[k] = overlaps(pairs[k]);
  }
  b2Manifold m;
  t0 = Clock::now();
  for (int rep = 0; rep < repeats; ++rep) {
    for (std::size_t k = 0; k < pairs.size(); ++k) {
      const Pair& q = pairs[k];
      const b2Transform xa(b2Vec2(static_cast<float>(q.ax), static_cast<float>(q.ay)),
                           b2Rot(static_cast<float>(q.aa)));
      const b2Transform xb(b2Vec2(static_cast<float>(q.bx), static_cast<float>(q.by)),
                           b2Rot(static_cast<float>(q.ba)));
      b2CollidePolygons(&m, &shape, xa, &shape, xb);
      if (m.pointCount > 0) {
        sink += m.points[0].localPoint.x;
        if (rep == 0) {
          ++box_touch;
          agree += ours_flag[k];
        }
      }
    }
  }
  const double box = std::chrono::duration<double>(Clock::now() - t0).count();
  const double evals = static_cast<double>(n_pairs) * repeats;
  std::printf("polygon pairs: %d %d-gons (circumradius 1), %d repeats, one thread\n", n_pairs, nv,
              repeats);
  std::printf("ours (world poses + polygon_overlap: overlap area, centroid, chord): %.1f ns "
              "per pair, %ld touching\n",
              1e9 * ours / evals, ours_touch);
  std::printf("Box2D 2.4 b2CollidePolygons (manifold, float): %.1f ns per pair, %ld touching, %ld "
              "of them touching in ours too\n",
              1e9 * box / evals, box_touch, agree);
  std::printf("ratio ours / Box2D cost per pair: %.2f (checksum %.3g)\n", ours / box, sink);
  return 0;
}
