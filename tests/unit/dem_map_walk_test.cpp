// The fast paths of the exact map (issue 7, cost of coupling): the mesh adjacency and edge
// lines, the walk from a hint triangle, and the one-or-two-piece shortcut for grains small
// against the triangles, each against the plain geometry it replaces.

#include "coupler/coupling_mesh.hpp"
#include "dem/coupling/mesh_locator.hpp"
#include "dem/coupling/overlap_area.hpp"
#include "dem/coupling/porosity_map.hpp"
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

using namespace dem::coupling;
constexpr double pi = std::numbers::pi;

TEST(DemMapWalk, AdjacencyAndEdgeLinesMatchTheMesh) {
  const auto mesh = jittered_mesh(12, 1.0, 3);
  const MeshLocator loc(mesh);
  int boundary = 0;
  for (std::int32_t t = 0; t < static_cast<std::int32_t>(mesh.n_triangles()); ++t) {
    const auto v = tri_of(mesh, static_cast<std::size_t>(t));
    for (int k = 0; k < 3; ++k) {
      const int j = (k + 1) % 3;
      const std::int32_t u = loc.neighbour(t, k);
      if (u < 0) {
        ++boundary;
      } else { // u has the same edge, the other way round
        bool found = false;
        for (int q = 0; q < 3; ++q) {
          found = found || (mesh.triangles[3 * u + q] == mesh.triangles[3 * t + j] &&
                            mesh.triangles[3 * u + (q + 1) % 3] == mesh.triangles[3 * t + k]);
        }
        EXPECT_TRUE(found) << "triangle " << t << " edge " << k;
        EXPECT_EQ(loc.neighbour(u,
                                [&] {
                                  for (int q = 0; q < 3; ++q) {
                                    if (mesh.triangles[3 * u + q] == mesh.triangles[3 * t + j])
                                      return q;
                                  }
                                  return -1;
                                }()),
                  t);
      }
      // The line: zero at both ends of the edge, the opposite vertex at +height.
      const double* l = loc.edge_lines(t) + 3 * k;
      const int o = (k + 2) % 3;
      EXPECT_NEAR(l[0] * v[2 * k] + l[1] * v[2 * k + 1] + l[2], 0.0, 1e-15);
      EXPECT_NEAR(l[0] * v[2 * j] + l[1] * v[2 * j + 1] + l[2], 0.0, 1e-15);
      EXPECT_NEAR(std::hypot(l[0], l[1]), 1.0, 1e-15);
      const double area = 0.5 * ((v[2] - v[0]) * (v[5] - v[1]) - (v[3] - v[1]) * (v[4] - v[0]));
      const double height =
          2.0 * area / std::hypot(v[2 * j] - v[2 * k], v[2 * j + 1] - v[2 * k + 1]);
      EXPECT_NEAR(l[0] * v[2 * o] + l[1] * v[2 * o + 1] + l[2], height, 1e-14);
    }
  }
  EXPECT_EQ(boundary, 4 * 12); // the square's edges
}

TEST(DemMapWalk, WalkFindsTheTriangleThatHoldsThePoint) {
  const auto mesh = jittered_mesh(20, 1.0, 5);
  const MeshLocator loc(mesh);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::uniform_int_distribution<std::int32_t> any(0, static_cast<std::int32_t>(mesh.n_triangles()) -
                                                         1);
  for (int k = 0; k < 2000; ++k) {
    const double x = u(rng), y = u(rng);
    const std::int32_t expected = loc.locate(x, y);
    // From a random triangle (a long walk, or the fallback) and from the answer itself.
    EXPECT_EQ(loc.locate_from(any(rng), x, y), expected) << x << " " << y;
    EXPECT_EQ(loc.locate_from(expected, x, y), expected);
  }
  EXPECT_EQ(loc.locate_from(3, 1.5, 0.5), -1); // off the mesh
  EXPECT_EQ(loc.locate_from(-1, 0.5, 0.5), loc.locate(0.5, 0.5));
}

TEST(DemMapWalk, SmallGrainPiecesEqualBruteForceAndHintsChangeNothing) {
  // Grains of radius 0.1-0.4 h: inside one triangle, across one edge, or near a vertex (the
  // general formula), and at the mesh edge (part outside).
  const int n = 16;
  const auto mesh = jittered_mesh(n, 1.0, 7);
  const MeshLocator loc(mesh);
  const auto areas = mesh.triangle_areas();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.02, 1.02), ur(0.1 / n, 0.4 / n);
  Shapes s;
  for (int k = 0; k < 3000; ++k) {
    s.x.push_back(u(rng));
    s.y.push_back(u(rng));
    s.radius.push_back(ur(rng));
  }
  CouplingSettings cfg;
  cfg.porosity_map = PorosityMethod::Exact;
  const PorosityMap m = map_porosity(s, loc, areas, cfg);
  // Brute force: every triangle, the wedge formula.
  std::vector<double> solid(mesh.n_triangles(), 0.0);
  for (std::size_t i = 0; i < s.size(); ++i) {
    for (std::size_t t = 0; t < mesh.n_triangles(); ++t) {
      solid[t] += disc_triangle_area(s.x[i], s.y[i], s.radius[i], tri_of(mesh, t));
    }
  }
  const double scale = pi * std::pow(0.4 / n, 2);
  for (std::size_t t = 0; t < solid.size(); ++t) {
    // The segment formula and the wedge sum agree to round-off of a grain's area.
    EXPECT_NEAR(m.solid[t], solid[t], 1e-12 * scale) << "triangle " << t;
  }
  // Hints (the centres moved a little since the last map): bitwise the same map.
  Shapes moved = s;
  std::normal_distribution<double> step(0.0, 0.05 / n);
  for (std::size_t i = 0; i < s.size(); ++i) {
    moved.x[i] += step(rng), moved.y[i] += step(rng);
  }
  const PorosityMap plain = map_porosity(moved, loc, areas, cfg);
  moved.hint = m.centre_tri;
  const PorosityMap hinted = map_porosity(moved, loc, areas, cfg);
  EXPECT_EQ(hinted.centre_tri, plain.centre_tri);
  EXPECT_EQ(hinted.porosity, plain.porosity);
  EXPECT_EQ(hinted.part_area, plain.part_area);
  EXPECT_EQ(hinted.totals_solid_area(), plain.totals_solid_area());
}

TEST(DemMapWalk, DiscsRoundAMeshNodeEqualTheWedgeFormulaPieceByPiece) {
  // Discs of radius 0.15-0.35 h centred within 1.5 r of an interior node, most of them over it:
  // cut by the fan's rays from the node (or walked, where they reach past the fan), each
  // triangle's piece against the wedge formula, and every grain's pieces against its area.
  const int n = 10;
  const auto mesh = jittered_mesh(n, 1.0, 5);
  const MeshLocator loc(mesh);
  const auto areas = mesh.triangle_areas();
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> ur(0.15 / n, 0.35 / n), unit(0.0, 1.0);
  std::uniform_int_distribution<int> node(1, n - 1);
  CouplingSettings cfg;
  cfg.porosity_map = PorosityMethod::Exact;
  int over_node = 0;
  for (int k = 0; k < 2000; ++k) {
    const int v = node(rng) * (n + 1) + node(rng); // an interior node of the grid
    const double r = ur(rng), rho = 1.5 * r * std::sqrt(unit(rng)), phi = 2.0 * pi * unit(rng);
    Shapes s;
    s.x = {mesh.xy[2 * v] + rho * std::cos(phi)};
    s.y = {mesh.xy[2 * v + 1] + rho * std::sin(phi)};
    s.radius = {r};
    over_node += rho < r;
    const PorosityMap m = map_porosity(s, loc, areas, cfg);
    const double disc = pi * r * r;
    double sum = 0.0;
    std::vector<double> got(mesh.n_triangles(), 0.0);
    for (std::size_t q = 0; q < m.part_tri.size(); ++q) {
      got[static_cast<std::size_t>(m.part_tri[q])] += m.part_area[q];
      sum += m.part_area[q];
    }
    // Round-off of a grain's area: the formulas agree to tens of ulps of pi r^2 (the wedge
    // formula's atan2 differences, the fan's asin). A disc near the square's side has a part
    // outside the mesh.
    double want_sum = 0.0;
    for (std::size_t t = 0; t < mesh.n_triangles(); ++t) {
      const double want = disc_triangle_area(s.x[0], s.y[0], r, tri_of(mesh, t));
      want_sum += want;
      ASSERT_NEAR(got[t], want, 1e-13 * disc) << "disc " << k << " triangle " << t;
    }
    EXPECT_NEAR(sum, want_sum, 1e-13 * disc) << "disc " << k;
  }
  EXPECT_GT(over_node, 600); // 44 % of the draws are over their node
}

TEST(DemMapWalk, DiscNearARightAngleIsTheDiscLessTwoSegments) {
  // One right triangle; a disc cut by both legs but clear of the corner and the hypotenuse:
  // pi r^2 - 2 (r^2 acos(d/r) - d sqrt(r^2 - d^2)), against the wedge formula.
  coupler::CouplingMesh mesh;
  mesh.xy = {0.0, 0.0, 1.0, 0.0, 0.0, 1.0};
  mesh.triangles = {0, 1, 2};
  const MeshLocator loc(mesh);
  const double r = 0.25, d = 0.2; // corner at 0.283 > r, hypotenuse at 0.424 > r
  const double expected =
      pi * r * r - 2.0 * (r * r * std::acos(d / r) - d * std::sqrt(r * r - d * d));
  EXPECT_NEAR(disc_triangle_area(d, d, r, {0.0, 0.0, 1.0, 0.0, 0.0, 1.0}), expected, 1e-15);
  Shapes s;
  s.x = {d};
  s.y = {d};
  s.radius = {r};
  CouplingSettings cfg;
  cfg.porosity_map = PorosityMethod::Exact;
  const PorosityMap m = map_porosity(s, loc, mesh.triangle_areas(), cfg);
  ASSERT_EQ(m.part_area.size(), 1u);
  EXPECT_NEAR(m.part_area[0], expected, 1e-15);
  // Obtuse corner (the formula's condition fails): the general formula, same answer.
  coupler::CouplingMesh obtuse;
  obtuse.xy = {0.0, 0.0, 1.0, 0.0, -0.3, 1.0};
  obtuse.triangles = {0, 1, 2};
  const MeshLocator loc2(obtuse);
  s.x = {0.08}; // both legs at 0.10-0.11 < r, the corner at 0.128 > r
  s.y = {0.1};
  s.radius = {0.12};
  const PorosityMap m2 = map_porosity(s, loc2, obtuse.triangle_areas(), cfg);
  ASSERT_EQ(m2.part_area.size(), 1u);
  EXPECT_NEAR(m2.part_area[0], disc_triangle_area(0.08, 0.1, 0.12, {0.0, 0.0, 1.0, 0.0, -0.3, 1.0}),
              1e-15);
}

} // namespace
