// Porosity maps and fluid forces of the DEM coupling: solid conservation for the exact map,
// the error the cheaper maps report, clamping, and the three force models against hand sums.

#include "coupler/coupling_mesh.hpp"
#include "dem/coupling/overlap_area.hpp"
#include "dem/coupling/porosity_map.hpp"
#include "dem/particles.hpp"
#include "dem/polygon.hpp"
#include "map_test_mesh.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

namespace {

using map_test::jittered_mesh;

using namespace dem::coupling;
constexpr double pi = std::numbers::pi;

// Non-overlapping discs on a jittered lattice over [-0.1, 1.1]^2 (some straddle the mesh edge,
// some lie outside it), plus a few elongated hexagons.
Shapes packing(double r, bool with_polygons) {
  Shapes s;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-0.1, 0.1), ua(0.0, pi);
  const double step = 2.5 * r;
  for (double y = -0.1; y < 1.1; y += step) {
    for (double x = -0.1; x < 1.1; x += step) {
      s.x.push_back(x + u(rng) * r);
      s.y.push_back(y + u(rng) * r);
      s.radius.push_back(r * (0.8 + u(rng)));
    }
  }
  if (with_polygons) {
    s.vertex.resize(s.size());
    for (std::size_t i = 0; i < s.size(); i += 7) {
      const double th = ua(rng), a = s.radius[i], b = 0.3 * s.radius[i];
      for (int k = 0; k < 6; ++k) {
        const double lx = a * std::cos(2 * pi * k / 6), ly = b * std::sin(2 * pi * k / 6);
        s.vertex[i].push_back(s.x[i] + lx * std::cos(th) - ly * std::sin(th));
        s.vertex[i].push_back(s.y[i] + lx * std::sin(th) + ly * std::cos(th));
      }
    }
  }
  return s;
}

double sent_solid(const PorosityMap& m, const std::vector<double>& areas) {
  double s = 0.0;
  for (std::size_t e = 0; e < areas.size(); ++e) {
    s += (1.0 - m.porosity[e]) * areas[e];
  }
  return s;
}

TEST(DemMapPorosity, ExactMapHoldsTheParticleAreaInsideTheMesh) {
  const auto mesh = jittered_mesh(20, 1.0, 3);
  const auto areas = mesh.triangle_areas();
  const MeshLocator loc(mesh);
  for (bool poly : {false, true}) {
    const Shapes s = packing(0.02, poly);
    CouplingSettings cfg;
    cfg.porosity_map = PorosityMethod::Exact;
    const PorosityMap m = map_porosity(s, loc, areas, cfg);
    // Independent truth: discs wholly inside [0, 1]^2 count whole, the rest by clipping to the
    // unit square (a convex polygon), which needs no mesh at all.
    double truth = 0.0, total = 0.0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      const double full = s.area(i);
      total += full;
      const double x = s.x[i], y = s.y[i], r = s.radius[i];
      if (x - r > 0 && x + r < 1 && y - r > 0 && y + r < 1) {
        truth += full; // wholly inside the square
        continue;
      }
      if (x + r < 0 || x - r > 1 || y + r < 0 || y - r > 1) {
        continue; // wholly outside
      }
      std::vector<double> shape = s.is_polygon(i) ? s.vertex[i] : std::vector<double>{};
      if (shape.empty()) {
        for (int k = 0; k < 8192; ++k) {
          shape.push_back(s.x[i] + s.radius[i] * std::cos(2 * pi * k / 8192));
          shape.push_back(s.y[i] + s.radius[i] * std::sin(2 * pi * k / 8192));
        }
      }
      double in = polygon_triangle_area(shape, {0, 0, 1, 0, 1, 1}) +
                  polygon_triangle_area(shape, {0, 0, 1, 1, 0, 1});
      // The polygonised disc misses (2 pi / N)^2 / 6 of its area: scale it back.
      if (!s.is_polygon(i)) {
        in *= full / polygon_area(shape);
      }
      truth += in;
    }
    EXPECT_LT(truth, 0.95 * total); // the packing straddles the mesh edge
    EXPECT_EQ(m.n_clamped, 0);
    EXPECT_GT(m.n_outside, 0);
    // Round-off of ~1e4 pieces and 800 triangle sums.
    EXPECT_NEAR(sent_solid(m, areas), m.particle_area_in_mesh, 1e-12 * truth);
    // Against the mesh-free truth: the disc polygonisation error after rescaling is ~1e-9.
    EXPECT_NEAR(m.particle_area_in_mesh, truth, 1e-8 * truth) << poly;
  }
}

TEST(DemMapPorosity, CheaperMapsReportTheirError) {
  const auto mesh = jittered_mesh(20, 1.0, 3);
  const auto areas = mesh.triangle_areas();
  const MeshLocator loc(mesh);
  const Shapes s = packing(0.02, true);
  CouplingSettings cfg;
  cfg.porosity_map = PorosityMethod::Exact;
  const PorosityMap exact = map_porosity(s, loc, areas, cfg);
  for (auto method : {PorosityMethod::Centroid, PorosityMethod::BoundingCircle}) {
    cfg.porosity_map = method;
    const PorosityMap m = map_porosity(s, loc, areas, cfg);
    // The checks' truth is the same whatever the map (same pieces, same sums).
    EXPECT_NEAR(m.particle_area_in_mesh, exact.particle_area_in_mesh,
                1e-13 * exact.particle_area_in_mesh);
    const double rel =
        std::abs(sent_solid(m, areas) - m.totals_solid_area()) / m.particle_area_in_mesh;
    // Centroid: particles straddling the mesh edge count whole or not at all; bounding circle:
    // the hexagons' circles are ~2.6x their area. Both errors are far above round-off.
    EXPECT_GT(rel, 1e-4) << to_string(method);
  }
}

TEST(DemMapPorosity, OverfilledTrianglesAreClampedAndCounted) {
  const auto mesh = jittered_mesh(40, 1.0, 5);
  const auto areas = mesh.triangle_areas();
  const MeshLocator loc(mesh);
  Shapes s; // a big disc on small triangles, under the centroid map: far more than A_e
  s.x = {0.5};
  s.y = {0.5};
  s.radius = {0.1};
  CouplingSettings cfg;
  cfg.porosity_map = PorosityMethod::Centroid;
  cfg.porosity_floor = 0.2;
  const PorosityMap m = map_porosity(s, loc, areas, cfg);
  EXPECT_EQ(m.n_clamped, 1);
  const auto e = static_cast<std::size_t>(m.centre_tri[0]);
  EXPECT_DOUBLE_EQ(m.porosity[e], 0.2);
  EXPECT_NEAR(m.mapped_area + m.clamped_area, pi * 0.01, 1e-15);
  EXPECT_NEAR(m.mapped_area, 0.8 * areas[e], 1e-15);
  // The solid_volume check's reference is the exact solid clamped per triangle (a disc over ~200
  // triangles keeps about 0.8 of its area): the centroid map's overfilling shows as a large error.
  EXPECT_GT(m.totals_solid_area() - sent_solid(m, areas), 0.5 * pi * 0.01);
}

TEST(DemMapPorosity, OverlappingDiscsClampButTheSolidVolumeCheckCloses) {
  const auto mesh = jittered_mesh(40, 1.0, 6);
  const auto areas = mesh.triangle_areas();
  const MeshLocator loc(mesh);
  Shapes s; // two discs overlapping by half a radius: triangles in the lens are covered twice
  s.x = {0.5, 0.58};
  s.y = {0.5, 0.5};
  s.radius = {0.05, 0.05};
  const PorosityMap m = map_porosity(s, loc, areas, CouplingSettings{});
  EXPECT_GT(m.n_clamped, 0);
  EXPECT_GT(m.clamped_area, 0.0);
  EXPECT_NEAR(m.particle_area_in_mesh, 2 * pi * 0.0025, 1e-15); // both wholly inside
  // Round-off of ~100 pieces.
  EXPECT_NEAR(sent_solid(m, areas), m.totals_solid_area(), 1e-13 * m.particle_area_in_mesh);
}

TEST(DemMapForce, OverlapForceMatchesTheCosimReference) {
  const auto mesh = jittered_mesh(16, 1.0, 8);
  const auto areas = mesh.triangle_areas();
  const MeshLocator loc(mesh);
  const Shapes s = packing(0.03, true);
  // A nonlinear nodal pressure, so the gradient differs per triangle.
  std::vector<double> p(mesh.n_nodes());
  for (std::size_t k = 0; k < p.size(); ++k) {
    p[k] = 1e5 * std::sin(3 * mesh.xy[2 * k]) * std::cos(2 * mesh.xy[2 * k + 1]);
  }
  const auto g = pressure_gradients(mesh, p);
  const double t = 0.01;
  CouplingSettings cfg;
  cfg.porosity_floor = 0.3; // some triangles clamp, so the share must enter the force
  const PorosityMap m = map_porosity(s, loc, areas, cfg);
  ASSERT_GT(m.n_clamped, 0);
  std::vector<double> fx, fy;
  std::int64_t outside = -1;
  const auto f = fluid_forces(s, m, g, t, ForceModel::Overlap, 0.7, fx, fy, &outside);
  std::array<double, 2> ref{0, 0};
  double gross = 0.0;
  for (std::size_t e = 0; e < areas.size(); ++e) {
    const double se = t * (1.0 - m.porosity[e]) * areas[e];
    ref[0] -= se * g[e][0], ref[1] -= se * g[e][1];
    gross += se * std::hypot(g[e][0], g[e][1]);
  }
  // cosim's action_reaction measure (difference over the gross force): round-off.
  EXPECT_LT(std::hypot(f[0] - ref[0], f[1] - ref[1]) / gross, 1e-13);
  EXPECT_EQ(outside, m.n_outside);
  EXPECT_GT(outside, 0);
}

TEST(DemMapForce, ModelsOnAUniformGradient) {
  const auto mesh = jittered_mesh(10, 1.0, 2);
  const auto areas = mesh.triangle_areas();
  const MeshLocator loc(mesh);
  Shapes s;
  s.x = {0.5, 0.5, 2.0};
  s.y = {0.5, 0.0, 2.0}; // inside; half outside across y = 0; wholly outside
  s.radius = {0.07, 0.05, 0.05};
  std::vector<double> p(mesh.n_nodes());
  const double gx = -300.0, gy = 1200.0, t = 0.5; // Pa/m, m
  for (std::size_t k = 0; k < p.size(); ++k) {
    p[k] = gx * mesh.xy[2 * k] + gy * mesh.xy[2 * k + 1];
  }
  const auto g = pressure_gradients(mesh, p);
  CouplingSettings cfg;
  const PorosityMap m = map_porosity(s, loc, areas, cfg);
  std::vector<double> fx, fy;
  std::int64_t outside = 0;
  fluid_forces(s, m, g, t, ForceModel::Overlap, 0.7, fx, fy, &outside);
  // Linear pressure: grad p is exact in every triangle, so F = -t |P ∩ mesh| grad p.
  const double a0 = pi * 0.07 * 0.07, a1 = pi * 0.05 * 0.05 / 2;
  EXPECT_NEAR(fx[0], -t * a0 * gx, 1e-9 * t * a0 * std::abs(gx)); // gradient round-off
  EXPECT_NEAR(fy[0], -t * a0 * gy, 1e-9 * t * a0 * gy);
  EXPECT_NEAR(fy[1], -t * a1 * gy, 1e-9 * t * a1 * gy);
  EXPECT_EQ(fx[2], 0.0);
  EXPECT_EQ(outside, 1);
  fluid_forces(s, m, g, t, ForceModel::Centroid, 0.7, fx, fy, &outside);
  EXPECT_NEAR(fy[0], -t * a0 * gy, 1e-9 * t * a0 * gy);
  // The half-outside disc's centre is on the boundary edge: it is held, and gets its whole area.
  EXPECT_NEAR(fy[1], -t * 2 * a1 * gy, 1e-9 * t * a1 * gy);
  EXPECT_EQ(outside, 1);
  // Seepage: each piece times its triangle's seepage factor (1 / solid fraction in a matrix).
  fluid_forces(s, m, g, t, ForceModel::Seepage, 0.7, fx, fy, &outside);
  double want = 0.0;
  for (std::uint32_t k = m.part_start[0]; k < m.part_start[1]; ++k) {
    want -=
        t * m.part_area[k] * g[m.part_tri[k]][1] * seepage_factor(m.porosity[m.part_tri[k]], 0.7);
  }
  EXPECT_NEAR(fy[0], want, 1e-12 * std::abs(want));
  EXPECT_GT(std::abs(fy[0]), std::abs(t * a0 * gy)); // dividing by 1 - phi < 1 enlarges it
}

TEST(DemMapPorosity, SeepageFactorIsBoundedAndReachesTheGrainsOwnVolume) {
  // In a matrix: 1 / (1 - phi) exactly; continuous at the limit; at most 1 / (1 - limit);
  // a lone grain (phi -> 1) feels grad p on its own volume (factor -> 1).
  for (const double phi : {0.0, 0.2, 0.45, 0.7}) {
    EXPECT_DOUBLE_EQ(seepage_factor(phi, 0.7), 1.0 / (1.0 - phi));
  }
  EXPECT_NEAR(seepage_factor(0.7 + 1e-12, 0.7), 1.0 / 0.3, 1e-9);
  for (double phi = 0.0; phi <= 1.0; phi += 0.001) {
    EXPECT_LE(seepage_factor(phi, 0.7), 1.0 / 0.3 + 1e-12) << phi;
  }
  EXPECT_DOUBLE_EQ(seepage_factor(1.0, 0.7), 1.0);

  // A grain alone in a triangle: one disc of radius 1 mm in a right triangle of legs 0.1 m,
  // phi = 1 - 6.3e-4, a linear pressure: F = -t a grad p (1 + 4.9e-3), not 1 / (1 - phi) =
  // 1,600x larger (what the unbounded factor gave: the 3.9 kN against 0.6 kN).
  coupler::CouplingMesh mesh;
  mesh.xy = {0.0, 0.0, 0.1, 0.0, 0.0, 0.1};
  mesh.triangles = {0, 1, 2};
  const MeshLocator loc(mesh);
  const auto areas = mesh.triangle_areas();
  Shapes s;
  s.x = {0.02};
  s.y = {0.02};
  s.radius = {1e-3};
  const PorosityMap m = map_porosity(s, loc, areas, CouplingSettings{});
  const double a = std::numbers::pi * 1e-6, t = 0.01, gx = -2.0e5; // m^2, m, Pa/m
  ASSERT_NEAR(m.porosity[0], 1.0 - a / areas[0], 1e-12);
  std::vector<double> p = {0.0, 0.1 * gx, 0.0}, fx, fy;
  const auto g = pressure_gradients(mesh, p);
  fluid_forces(s, m, g, t, ForceModel::Seepage, 0.7, fx, fy);
  const double own = -t * a * gx;
  EXPECT_NEAR(fx[0] / own, seepage_factor(m.porosity[0], 0.7), 1e-9);
  EXPECT_LT(fx[0] / own, 1.01);
  EXPECT_GE(fx[0] / own, 1.0);
}

// Hard case: triangles much smaller than the grains (h/d = 0.2) and much larger (h/d ~ 17).
// The exact map and the overlap force are exact at any ratio (areas and a linear pressure);
// the centroid map's porosity field is fair at h/d ~ 17 and meaningless at 0.2 (each triangle
// empty or full), which is the range dem_solver warns outside (2 <= h/d <= 20).
TEST(DemMapPorosity, MeshScaleExtremesKeepTheExactFieldsExact) {
  const double r = 0.01;              // m, mean radius: d ~ 0.02
  const Shapes s = packing(r, false); // ~40 % solid
  struct Case {
    int n;            // cells per side of the unit square
    double max_l1;    // bound on the centroid map's porosity error (area-weighted L1)
    bool meaningless; // the error is of the order of the porosity itself
  };
  for (const Case c : {Case{250, 1.0, true}, Case{3, 0.05, false}}) {
    const auto mesh = jittered_mesh(c.n, 1.0, 9);
    const auto areas = mesh.triangle_areas();
    const MeshLocator loc(mesh);
    CouplingSettings cfg;
    const PorosityMap exact = map_porosity(s, loc, areas, cfg);
    // Exact at any h/d: the solid sent is the grains' area in the mesh (round-off).
    EXPECT_NEAR(sent_solid(exact, areas), exact.particle_area_in_mesh,
                1e-12 * exact.particle_area_in_mesh)
        << c.n;
    // The overlap force on a linear pressure is -t a_p grad p for every grain wholly inside.
    std::vector<double> p(mesh.n_nodes()), fx, fy;
    for (std::size_t k = 0; k < p.size(); ++k) {
      p[k] = 3.0e4 * mesh.xy[2 * k] - 1.0e4 * mesh.xy[2 * k + 1];
    }
    const auto g = pressure_gradients(mesh, p);
    fluid_forces(s, exact, g, 0.01, ForceModel::Overlap, 0.7, fx, fy);
    double worst = 0.0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      const double ri = s.radius[i];
      if (s.x[i] - ri < 0.0 || s.x[i] + ri > 1.0 || s.y[i] - ri < 0.0 || s.y[i] + ri > 1.0) {
        continue;
      }
      const double want = -0.01 * pi * ri * ri * 3.0e4;
      worst = std::max(worst, std::abs(fx[i] / want - 1.0));
    }
    EXPECT_LT(worst, 1e-9) << c.n; // the disc-triangle areas' round-off, summed over pieces
    // The centroid map against the exact porosity field.
    cfg.porosity_map = PorosityMethod::Centroid;
    const PorosityMap cheap = map_porosity(s, loc, areas, cfg);
    double l1 = 0.0, total = 0.0;
    for (std::size_t e = 0; e < areas.size(); ++e) {
      l1 += std::abs(cheap.porosity[e] - exact.porosity[e]) * areas[e];
      total += areas[e];
    }
    l1 /= total;
    std::printf("h = 1/%d: exact-map force error %.2e, centroid porosity L1 error %.3f\n", c.n,
                worst, l1);
    EXPECT_LT(l1, c.max_l1) << c.n;
    if (c.meaningless) {
      EXPECT_GT(l1, 0.2) << "h/d = 0.2: the centroid field should be far from the exact one";
    }
  }
}

TEST(DemMapPorosity, PolygonGrainsOfTheDemMapByTheirShape) {
  dem::Particles p;
  // A 4 x 1 mm rectangle rotated 30 degrees, and a disc.
  p.polygons.push_back(
      dem::Polygon::from_vertices({-2e-3, 2e-3, 2e-3, -2e-3}, {-0.5e-3, -0.5e-3, 0.5e-3, 0.5e-3}));
  p.add_polygon(0, 0, 0.5, 0.5, pi / 6, 2650.0, 1.0);
  p.add_disc(1, 0.3, 0.3, 1e-3, 2650.0, 1.0);
  const Shapes s = shapes_of(p);
  ASSERT_TRUE(s.is_polygon(0));
  EXPECT_FALSE(s.is_polygon(1));
  // The world vertices carry the rounding of x ~ 0.5 m (1e-16 m), 1e-13 of a 1 mm grain.
  EXPECT_NEAR(s.area(0), 4e-6, 1e-13 * 4e-6);
  // The first vertex, rotated by 30 degrees about the centre.
  EXPECT_NEAR(s.vertex[0][0], 0.5 + std::cos(pi / 6) * -2e-3 - std::sin(pi / 6) * -0.5e-3, 1e-15);
  // Exact vs bounding circle on a mesh with triangles about the grain size: the circle (radius
  // ~2.06 mm, 3.3x the rectangle's area) overstates the solid, the exact map does not.
  const auto mesh = jittered_mesh(300, 1.0, 1);
  const auto areas = mesh.triangle_areas();
  const MeshLocator loc(mesh);
  CouplingSettings cfg;
  const PorosityMap exact = map_porosity(s, loc, areas, cfg);
  // Round-off of ~20 pieces, each clipped in the grain's own frame (1e-12 relative).
  EXPECT_NEAR(sent_solid(exact, areas), 4e-6 + pi * 1e-6, 1e-12 * 7.14e-6);
  cfg.porosity_map = PorosityMethod::BoundingCircle;
  const PorosityMap bc = map_porosity(s, loc, areas, cfg);
  const double r = s.radius[0];
  EXPECT_NEAR(sent_solid(bc, areas) - sent_solid(exact, areas), pi * r * r - 4e-6, 1e-16);
}

TEST(DemMapSettings, ParseNamesTheValue) {
  EXPECT_EQ(parse_porosity_method("bounding_circle"), PorosityMethod::BoundingCircle);
  EXPECT_EQ(parse_force_model("seepage"), ForceModel::Seepage);
  try {
    parse_porosity_method("voronoi");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("voronoi"), std::string::npos);
  }
}

} // namespace
