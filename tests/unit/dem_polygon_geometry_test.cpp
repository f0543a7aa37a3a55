// Superquadric polygons and the convex clipping against closed-form areas, centroids and
// second moments.

#include "dem/polygon.hpp"
#include "dem/polygon_contact.hpp"
#include "dem/superquadric.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using namespace dem;
constexpr double kPi = std::numbers::pi;

TEST(DemPolygonGeometry, RegularPolygonFromCircularTemplate) {
  // m = 2, a = b = R samples a regular n-gon of circumradius R:
  // A = n/2 R^2 sin(2 pi/n), J = A R^2 (2 + cos(2 pi/n)) / 6.
  const double r = 1.5e-3;
  for (int n : {3, 4, 5, 6, 8, 13}) {
    const Polygon p = Superquadric{r, r, 2.0, n, 0.3}.polygon();
    const double s = std::sin(2.0 * kPi / n), c = std::cos(2.0 * kPi / n);
    const double area = 0.5 * n * r * r * s;
    const double j = area * r * r * (2.0 + c) / 6.0;
    // Round-off only: the sums have at most 13 terms of size r^2.
    EXPECT_NEAR(p.area, area, 1e-12 * area) << n;
    EXPECT_NEAR(p.second_moment, j, 1e-12 * j) << n;
    EXPECT_NEAR(p.bounding_radius, r, 1e-12 * r) << n;
    EXPECT_EQ(p.n_vertices(), static_cast<std::size_t>(n));
  }
}

TEST(DemPolygonGeometry, RectangleAndRhombusLimits) {
  // m = 1, n = 4: the rhombus with diagonals 2a, 2b: A = 2ab, J = A (a^2 + b^2) / 6.
  const double a = 2.0, b = 0.5;
  const Polygon rh = Superquadric{a, b, 1.0, 4, 0.0}.polygon();
  EXPECT_NEAR(rh.area, 2.0 * a * b, 1e-12);
  EXPECT_NEAR(rh.second_moment, 2.0 * a * b * (a * a + b * b) / 6.0, 1e-12);
  // m -> infinity: the 2a x 2b rectangle, J = A (4a^2 + 4b^2) / 12; at m = 200 with n = 400 the
  // sampled corners are within O(1/n + 1/m) of the rectangle's, so allow 2%.
  const Polygon re = Superquadric{a, b, 200.0, 400, 0.0}.polygon();
  EXPECT_NEAR(re.area, 4.0 * a * b, 0.02 * 4.0 * a * b);
  const double j = 4.0 * a * b * (4.0 * a * a + 4.0 * b * b) / 12.0;
  EXPECT_NEAR(re.second_moment, j, 0.02 * j);
  // m = 2: the ellipse as n grows, A -> pi a b with an O(1/n^2) error (2 pi^2/(3 n^2) rel.).
  const Polygon el = Superquadric{a, b, 2.0, 256, 0.7}.polygon();
  EXPECT_NEAR(el.area, kPi * a * b, 2.0 * (2.0 * kPi * kPi / (3.0 * 256 * 256)) * kPi * a * b);
  EXPECT_LT(el.area, kPi * a * b); // inscribed
}

TEST(DemPolygonGeometry, LeverArmOfTheNormalForce) {
  // The largest |(p - c) x n| over the boundary points p with their normals n: half the edge
  // for a regular polygon (the foot of the apothem is the edge's midpoint), r sin(pi/n) with
  // circumradius r; half the long side for a rectangle. Round-off only.
  const double r = 1.5e-3;
  for (int n : {3, 4, 6, 8}) {
    const Polygon p = Superquadric{r, r, 2.0, n, 0.4}.polygon();
    EXPECT_NEAR(p.lever_arm(), r * std::sin(kPi / n), 1e-12 * r) << n;
  }
  const Polygon rect = Polygon::from_vertices({0.0, 4.0, 4.0, 0.0}, {0.0, 0.0, 1.0, 1.0});
  EXPECT_NEAR(rect.lever_arm(), 2.0, 1e-12);
  EXPECT_LT(rect.lever_arm(), rect.bounding_radius); // sqrt(4.25): the arm is always shorter
}

TEST(DemPolygonGeometry, CentroidAtOriginAndRotationInvariant) {
  const Superquadric q{1.0, 0.6, 3.5, 11, 0.0};
  const Polygon p0 = q.polygon();
  Superquadric q1 = q;
  q1.angle = 1.1;
  const Polygon p1 = q1.polygon();
  double area, cx, cy;
  polygon_area_centroid(p1.vx.data(), p1.vy.data(), p1.n_vertices(), area, cx, cy);
  EXPECT_NEAR(cx, 0.0, 1e-14); // from_vertices recentres; round-off of O(1) numbers
  EXPECT_NEAR(cy, 0.0, 1e-14);
  // Area and polar moment do not depend on the angle (n = 11 is not symmetric about x, so the
  // centroid shift matters and is included).
  EXPECT_NEAR(p0.area, p1.area, 1e-13);
  EXPECT_NEAR(p0.second_moment, p1.second_moment, 1e-13);
}

TEST(DemPolygonGeometry, RejectsNonConvexAndBadInput) {
  try {
    (void)Superquadric{1.0, 1.0, 0.5, 8, 0.0}.polygon();
    FAIL() << "m = 0.5 accepted";
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("m = 0.5"), std::string::npos) << what;
    EXPECT_NE(what.find("non-convex"), std::string::npos) << what;
  }
  EXPECT_THROW((void)Superquadric({1.0, 1.0, 2.0, 2, 0.0}).polygon(), std::invalid_argument);
  EXPECT_THROW((void)Superquadric({-1.0, 1.0, 2.0, 6, 0.0}).polygon(), std::invalid_argument);
  EXPECT_THROW((void)Superquadric({1.0, 0.0, 2.0, 6, 0.0}).polygon(), std::invalid_argument);
  // A clockwise list and a dented one.
  EXPECT_THROW(Polygon::from_vertices({0, 0, 1}, {0, 1, 0}), std::invalid_argument);
  EXPECT_THROW(Polygon::from_vertices({0, 2, 1, 2, 0}, {0, 0, 1, 2, 2}), std::invalid_argument);
}

TEST(DemPolygonGeometry, ClippingOfKnownOverlaps) {
  std::vector<double> ox, oy, tx, ty;
  // Two unit squares, the second shifted by (0.5, 0.25): overlap 0.5 x 0.75.
  const double ax[] = {0, 1, 1, 0}, ay[] = {0, 0, 1, 1};
  const double bx[] = {0.5, 1.5, 1.5, 0.5}, by[] = {0.25, 0.25, 1.25, 1.25};
  clip_convex(ax, ay, 4, bx, by, 4, ox, oy, tx, ty);
  double area, cx, cy;
  polygon_area_centroid(ox.data(), oy.data(), ox.size(), area, cx, cy);
  EXPECT_NEAR(area, 0.375, 1e-15);
  EXPECT_NEAR(cx, 0.75, 1e-15);
  EXPECT_NEAR(cy, 0.625, 1e-15);
  // A square and the same square rotated 45 degrees about its centre: the overlap is the
  // regular octagon, area 2 (sqrt 2 - 1) s^2 for side s = 1.
  const double c = 0.5, h = std::sqrt(0.5);
  const double dx[] = {c + h, c, c - h, c}, dy[] = {c, c + h, c, c - h};
  clip_convex(ax, ay, 4, dx, dy, 4, ox, oy, tx, ty);
  EXPECT_EQ(ox.size(), 8u);
  EXPECT_NEAR(polygon_area(ox.data(), oy.data(), ox.size()), 2.0 * (std::sqrt(2.0) - 1.0), 1e-14);
  // Apart: empty.
  const double fx[] = {2, 3, 3, 2}, fy[] = {0, 0, 1, 1};
  clip_convex(ax, ay, 4, fx, fy, 4, ox, oy, tx, ty);
  EXPECT_TRUE(ox.empty());
}

TEST(DemPolygonGeometry, OverlapChordNormalAndCentroid) {
  OverlapScratch s;
  OverlapGeometry g;
  // A square i resting on a wide slab j with depth d: chord = width of the overlap along the
  // face, normal = the slab's outward normal (0, 1), centroid in the middle of the sliver.
  const double d = 1e-3;
  const double ix[] = {0, 1, 1, 0}, iy[] = {-d, -d, 1 - d, 1 - d};
  const double jx[] = {-5, 5, 5, -5}, jy[] = {-1, -1, 0, 0};
  ASSERT_TRUE(polygon_overlap(ix, iy, 4, jx, jy, 4, 0.0, 1.0, g, s));
  EXPECT_NEAR(g.area, d, 1e-15);
  EXPECT_NEAR(g.chord, 1.0, 1e-12);
  EXPECT_NEAR(g.nx, 0.0, 1e-12);
  EXPECT_NEAR(g.ny, 1.0, 1e-12);
  EXPECT_NEAR(g.px, 0.5, 1e-12);
  EXPECT_NEAR(g.py, -0.5 * d, 1e-12);
  // A diamond's vertex poking depth d into the slab: triangle of half width d, area d^2,
  // chord 2d, normal (0, 1).
  const double kx[] = {0, 1, 0, -1}, ky[] = {-d, 1 - d, 2 - d, 1 - d};
  ASSERT_TRUE(polygon_overlap(kx, ky, 4, jx, jy, 4, 0.0, 1.0, g, s));
  EXPECT_NEAR(g.area, d * d, 1e-15);
  EXPECT_NEAR(g.chord, 2.0 * d, 1e-12);
  EXPECT_NEAR(g.ny, 1.0, 1e-9);
  EXPECT_NEAR(g.py, -d / 3.0, 1e-12);
  // Against a line wall y = 0 (normal +y): the same sliver.
  ASSERT_TRUE(half_plane_overlap(ix, iy, 4, 0.0, 0.0, 0.0, 1.0, g, s));
  EXPECT_NEAR(g.area, d, 1e-15);
  EXPECT_NEAR(g.chord, 1.0, 1e-12);
  // Normal symmetry: swapping i and j flips the normal.
  const double sx[] = {0.5, 1.5, 1.5, 0.5}, sy[] = {0.9, 0.9, 1.9, 1.9};
  OverlapGeometry g2;
  ASSERT_TRUE(polygon_overlap(ix, iy, 4, sx, sy, 4, 0.0, -1.0, g, s));
  ASSERT_TRUE(polygon_overlap(sx, sy, 4, ix, iy, 4, 0.0, 1.0, g2, s));
  EXPECT_NEAR(g.nx, -g2.nx, 1e-12);
  EXPECT_NEAR(g.ny, -g2.ny, 1e-12);
  EXPECT_NEAR(g.area, g2.area, 1e-15);
  EXPECT_NEAR(g.chord, g2.chord, 1e-12);
}

// The kernel's shortcuts (lines whose half-plane holds the other's bounding circle skipped,
// separating axes tried before any clip) against the plain clip of every line, and the area
// against the independent clip_convex, on random near-touching pairs of superquadric polygons.
TEST(DemPolygonGeometry, KernelShortcutsGiveThePlainClip) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  struct Placed {
    std::vector<double> x, y, nx, ny;
    ShapeView view;
  };
  const auto place = [](const Polygon& poly, double cx, double cy, double angle) {
    Placed w;
    const double c = std::cos(angle), sn = std::sin(angle);
    const std::size_t n = poly.n_vertices();
    for (std::size_t k = 0; k < n; ++k) {
      w.x.push_back(cx + c * poly.vx[k] - sn * poly.vy[k]);
      w.y.push_back(cy + sn * poly.vx[k] + c * poly.vy[k]);
    }
    double scale = 0.0;
    for (std::size_t k = 0, l = n - 1; k < n; l = k++) {
      const double ex = w.x[k] - w.x[l], ey = w.y[k] - w.y[l], e = std::hypot(ex, ey);
      w.nx.push_back(-ey / e);
      w.ny.push_back(ex / e);
      scale = std::max(scale, e);
    }
    w.view = {w.x.data(), w.y.data(), w.nx.data(),          w.ny.data(), n,
              cx,         cy,         poly.bounding_radius, scale};
    return w;
  };
  OverlapScratch s;
  std::vector<double> ox, oy, tx, ty;
  int touching = 0, apart = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    const auto shape = [&] {
      const double a = 1e-3 * (0.5 + u(rng)), b = a * (0.5 + 0.5 * u(rng));
      return Superquadric{a, b, 2.0 + 4.0 * u(rng), 3 + static_cast<int>(7.0 * u(rng)), u(rng)}
          .polygon();
    };
    const Polygon pa = shape(), pb = shape();
    const double dir = 2.0 * kPi * u(rng);
    // Centres from 0.5 to 1.05 of the bounding radii's sum apart: deep, shallow and apart.
    const double d = (0.5 + 0.55 * u(rng)) * (pa.bounding_radius + pb.bounding_radius);
    const Placed a = place(pa, d * std::cos(dir), d * std::sin(dir), 2.0 * kPi * u(rng));
    const Placed b = place(pb, 0.0, 0.0, 2.0 * kPi * u(rng));
    OverlapGeometry fast, plain;
    const bool hit_fast = polygon_overlap(a.view, b.view, a.view.cx, a.view.cy, fast, s);
    const bool hit_plain = polygon_overlap(a.x.data(), a.y.data(), a.x.size(), b.x.data(),
                                           b.y.data(), b.x.size(), a.view.cx, a.view.cy, plain, s);
    ASSERT_EQ(hit_fast, hit_plain) << "trial " << trial;
    // The kept edge (`apart`) changes what a call costs, never what it returns: every value
    // it can hold, those of the edges that do not separate and one past the ends included,
    // gives the call without it bitwise, and a pair found apart leaves an edge that is
    // tried first next time.
    std::vector<std::uint16_t> hints{0};
    for (std::uint16_t q = 1; q <= b.view.n + 1; ++q) {
      hints.push_back(q);
    }
    for (std::uint16_t q = 1; q <= a.view.n + 1; ++q) {
      hints.push_back(static_cast<std::uint16_t>(0x8000 | q));
    }
    for (const std::uint16_t h : hints) {
      std::uint16_t kept = h;
      OverlapGeometry hinted;
      ASSERT_EQ(polygon_overlap(a.view, b.view, a.view.cx, a.view.cy, hinted, s, &kept), hit_fast)
          << "trial " << trial << " hint " << h;
      if (hit_fast) {
        EXPECT_EQ(kept, 0) << "trial " << trial;
        EXPECT_EQ(hinted.area, fast.area) << "trial " << trial << " hint " << h;
        EXPECT_EQ(hinted.nx, fast.nx) << "trial " << trial << " hint " << h;
        EXPECT_EQ(hinted.chord, fast.chord) << "trial " << trial << " hint " << h;
      } else if (kept != h && kept != 0) { // found by the search: that edge separates them
        const bool of_a = (kept & 0x8000) != 0;
        const std::size_t q = (kept & 0x7fff) - 1u;
        const Placed& sh = of_a ? a : b;
        const Placed& o = of_a ? b : a;
        ASSERT_LT(q, sh.view.n);
        const std::size_t l = q == 0 ? sh.view.n - 1 : q - 1;
        for (std::size_t k = 0; k < o.view.n; ++k) {
          EXPECT_LT((o.x[k] - sh.x[l]) * sh.nx[q] + (o.y[k] - sh.y[l]) * sh.ny[q], 0.0)
              << "trial " << trial;
        }
      }
    }
    clip_convex(a.x.data(), a.y.data(), a.x.size(), b.x.data(), b.y.data(), b.x.size(), ox, oy, tx,
                ty);
    const double clip_area = ox.size() >= 3 ? polygon_area(ox.data(), oy.data(), ox.size()) : 0.0;
    const double scale = pa.area + pb.area; // round-off of areas of this size
    if (!hit_fast) {
      EXPECT_LE(clip_area, 1e-13 * scale) << "trial " << trial;
      ++apart;
      continue;
    }
    ++touching;
    EXPECT_NEAR(fast.area, plain.area, 1e-13 * scale) << "trial " << trial;
    EXPECT_NEAR(fast.area, clip_area, 1e-13 * scale) << "trial " << trial;
    EXPECT_NEAR(fast.nx, plain.nx, 1e-9) << "trial " << trial;
    EXPECT_NEAR(fast.ny, plain.ny, 1e-9) << "trial " << trial;
    EXPECT_NEAR(fast.chord, plain.chord, 1e-9 * (pa.bounding_radius + pb.bounding_radius));
  }
  // Both kinds well represented (the draw puts about half the pairs apart).
  EXPECT_GT(touching, 1000);
  EXPECT_GT(apart, 500);
}

TEST(DemPolygonGeometry, DiscPolygonHasTheDiscArea) {
  std::vector<double> x, y;
  disc_polygon(0.3, -0.2, 2e-3, x, y);
  EXPECT_NEAR(polygon_area(x.data(), y.data(), x.size()), kPi * 4e-6, 1e-12 * kPi * 4e-6);
}

} // namespace
