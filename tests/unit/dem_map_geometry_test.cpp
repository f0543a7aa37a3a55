// The coupling geometry of the DEM: locator against brute force, disc-triangle and
// polygon-triangle areas against analytic answers and a refined polygonisation.

#include "coupler/coupling_mesh.hpp"
#include "dem/coupling/mesh_locator.hpp"
#include "dem/coupling/overlap_area.hpp"
#include "map_test_mesh.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

namespace {

using map_test::jittered_mesh;
using map_test::tri_of;

using dem::coupling::disc_triangle_area;
using dem::coupling::MeshLocator;
using dem::coupling::polygon_area;
using dem::coupling::polygon_triangle_area;
constexpr double pi = std::numbers::pi;

double seg_dist(double px, double py, double ax, double ay, double bx, double by) {
  const double ex = bx - ax, ey = by - ay;
  const double t = std::clamp(((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey), 0.0, 1.0);
  return std::hypot(ax + t * ex - px, ay + t * ey - py);
}

bool inside(const std::array<double, 6>& v, double x, double y) {
  auto s = [&](int a, int b) {
    return (v[2 * b] - v[2 * a]) * (y - v[2 * a + 1]) -
           (v[2 * b + 1] - v[2 * a + 1]) * (x - v[2 * a]);
  };
  return s(0, 1) >= 0 && s(1, 2) >= 0 && s(2, 0) >= 0;
}

std::vector<double> circle_polygon(double cx, double cy, double r, int n) {
  std::vector<double> p;
  for (int k = 0; k < n; ++k) {
    p.push_back(cx + r * std::cos(2 * pi * k / n));
    p.push_back(cy + r * std::sin(2 * pi * k / n));
  }
  return p;
}

TEST(DemMapLocator, PointsAndDiscsMatchBruteForce) {
  const auto mesh = jittered_mesh(24, 2.0, 7);
  const MeshLocator loc(mesh);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.2, 2.2), ur(0.005, 0.3);
  std::vector<std::int32_t> got;
  int n_in = 0;
  for (int q = 0; q < 3000; ++q) {
    const double x = u(rng), y = u(rng), r = ur(rng);
    std::int32_t want = -1;
    std::vector<std::int32_t> want_disc;
    for (std::size_t t = 0; t < mesh.n_triangles(); ++t) {
      const auto v = tri_of(mesh, t);
      const bool in = inside(v, x, y);
      if (in && want < 0) {
        want = static_cast<std::int32_t>(t);
      }
      if (in || seg_dist(x, y, v[0], v[1], v[2], v[3]) < r ||
          seg_dist(x, y, v[2], v[3], v[4], v[5]) < r ||
          seg_dist(x, y, v[4], v[5], v[0], v[1]) < r) {
        want_disc.push_back(static_cast<std::int32_t>(t));
      }
    }
    // Random points never land on a shared edge, so the holder is unique.
    ASSERT_EQ(loc.locate(x, y), want) << x << " " << y;
    n_in += want >= 0;
    loc.triangles_overlapping_disc(x, y, r, got);
    std::sort(got.begin(), got.end());
    ASSERT_EQ(got, want_disc) << x << " " << y << " " << r;
  }
  EXPECT_GT(n_in, 2000); // most queries fall inside, some outside: both branches are exercised
}

TEST(DemMapArea, AnalyticCases) {
  const std::array<double, 6> big{-10.0, 0.0, 10.0, 0.0, 0.0, 10.0};
  // Round-off only: these are sums of a few well-conditioned terms.
  const double tol = 1e-13;
  EXPECT_NEAR(disc_triangle_area(0.0, 3.0, 1.0, big), pi, tol * pi);         // inside
  EXPECT_NEAR(disc_triangle_area(0.0, 0.0, 1.0, big), pi / 2, tol * pi);     // half disc
  EXPECT_NEAR(disc_triangle_area(0.0, 1.0, 1.0, big), pi, tol * pi);         // tangent inside
  EXPECT_NEAR(disc_triangle_area(0.0, -1.0, 1.0, big), 0.0, tol * pi);       // tangent outside
  EXPECT_NEAR(disc_triangle_area(0.0, -5.0, 1.0, big), 0.0, 0.0);            // far away
  EXPECT_NEAR(disc_triangle_area(0.0, 3.0, 100.0, big), 100.0, tol * 100.0); // triangle inside
  const std::array<double, 6> sector{
      0.0, 0.0, 10.0, 0.0, 10 * std::cos(pi / 3), 10 * std::sin(pi / 3)};
  EXPECT_NEAR(disc_triangle_area(0.0, 0.0, 2.0, sector), 4 * pi / 6, tol * pi); // 60° sector
  // Clockwise vertices give the same area.
  const std::array<double, 6> cw{big[0], big[1], big[4], big[5], big[2], big[3]};
  EXPECT_NEAR(disc_triangle_area(0.0, 0.0, 1.0, cw), pi / 2, tol * pi);
  // A disc cut by a chord at distance d from the centre: the circular segment is lost.
  const double d = 0.4, r = 1.0;
  const double segment = r * r * std::acos(d / r) - d * std::sqrt(r * r - d * d);
  EXPECT_NEAR(disc_triangle_area(0.0, d, r, big), pi - segment, tol * pi);
}

TEST(DemMapArea, RandomCasesMatchRefinedPolygonisation) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0), ur(0.05, 1.5);
  int n_partial = 0;
  for (int q = 0; q < 200; ++q) {
    std::array<double, 6> t{};
    for (double& c : t) {
      c = u(rng);
    }
    const double cx = u(rng), cy = u(rng), r = ur(rng);
    const double exact = disc_triangle_area(cx, cy, r, t);
    // Inscribed polygons converge as 1/N^2; Richardson on N and 2N leaves O(1/N^3).
    const double a1 = polygon_triangle_area(circle_polygon(cx, cy, r, 4096), t);
    const double a2 = polygon_triangle_area(circle_polygon(cx, cy, r, 8192), t);
    const double extrapolated = (4 * a2 - a1) / 3;
    const double tri = polygon_area(std::vector<double>(t.begin(), t.end()));
    n_partial += exact > 1e-3 * tri && exact < (1 - 1e-3) * std::min(tri, pi * r * r);
    EXPECT_NEAR(exact, extrapolated, 1e-6) << q;
  }
  EXPECT_GT(n_partial, 50); // most cases cut the circle by at least one edge
}

TEST(DemMapArea, DiscPiecesOverAMeshSumToItsArea) {
  const auto mesh = jittered_mesh(40, 1.0, 3);
  const MeshLocator loc(mesh);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(0.3, 0.7), ur(0.01, 0.25);
  std::vector<std::int32_t> cand;
  for (int q = 0; q < 100; ++q) {
    const double x = u(rng), y = u(rng), r = ur(rng);
    loc.triangles_overlapping_disc(x, y, r, cand);
    double sum = 0.0;
    for (const auto t : cand) {
      sum += disc_triangle_area(x, y, r, tri_of(mesh, t));
    }
    // Round-off of up to a few hundred pieces, each exact to a few ulps.
    EXPECT_NEAR(sum, pi * r * r, 1e-13 * pi * r * r) << cand.size() << " pieces";
  }
}

TEST(DemMapArea, PolygonClipping) {
  const std::array<double, 6> big{-10.0, 0.0, 10.0, 0.0, 0.0, 10.0};
  const std::vector<double> square{-1, 1, 1, 1, 1, 3, -1, 3};
  EXPECT_DOUBLE_EQ(polygon_triangle_area(square, big), 4.0);
  const std::vector<double> straddling{-1, -1, 1, -1, 1, 1, -1, 1}; // half below the edge y = 0
  EXPECT_NEAR(polygon_triangle_area(straddling, big), 2.0, 1e-14);
  const std::vector<double> reversed{-1, 1, 1, 1, 1, -1, -1, -1}; // clockwise
  EXPECT_NEAR(polygon_triangle_area(reversed, big), 2.0, 1e-14);
  const std::vector<double> far{20, 20, 21, 20, 21, 21};
  EXPECT_EQ(polygon_triangle_area(far, big), 0.0);
  // A polygon swallowing the triangle leaves the triangle.
  const std::vector<double> huge{-100, -100, 100, -100, 100, 100, -100, 100};
  EXPECT_NEAR(polygon_triangle_area(huge, big), 100.0, 1e-12);
  // Random convex polygons (elongated hexagons) over a mesh: pieces sum to the polygon area.
  const auto mesh = jittered_mesh(30, 1.0, 4);
  const MeshLocator loc(mesh);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(0.3, 0.7), ua(0.0, pi);
  std::vector<std::int32_t> cand;
  for (int q = 0; q < 50; ++q) {
    const double cx = u(rng), cy = u(rng), th = ua(rng);
    std::vector<double> p;
    for (int k = 0; k < 6; ++k) {
      const double lx = 0.2 * std::cos(2 * pi * k / 6), ly = 0.05 * std::sin(2 * pi * k / 6);
      p.push_back(cx + lx * std::cos(th) - ly * std::sin(th));
      p.push_back(cy + lx * std::sin(th) + ly * std::cos(th));
    }
    loc.candidates_in_box(cx - 0.2, cy - 0.2, cx + 0.2, cy + 0.2, cand);
    double sum = 0.0;
    for (const auto t : cand) {
      sum += polygon_triangle_area(p, tri_of(mesh, t));
    }
    EXPECT_NEAR(sum, polygon_area(p), 1e-13 * polygon_area(p)); // round-off of the clipping
  }
}

} // namespace
