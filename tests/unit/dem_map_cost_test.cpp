// The cost of one exchange's mapping (porosity + fluid force) for 1e4 particles on a ~1e4
// triangle mesh, per method, printed for the record. The bound catches a lost locator (a
// brute-force search would be ~1e8 triangle tests, seconds per exchange).

#include "coupler/coupling_mesh.hpp"
#include "dem/coupling/porosity_map.hpp"
#include "map_test_mesh.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

namespace {

using namespace dem::coupling;

TEST(DemMapCost, TenThousandParticlesOnTenThousandTriangles) {
  const int n = 71; // 2 * 71^2 = 10082 triangles over [0, 1]^2
  const coupler::CouplingMesh mesh = map_test::jittered_mesh(n, 1.0, 4);
  const auto areas = mesh.triangle_areas();
  std::vector<double> p(mesh.n_nodes());
  for (std::size_t k = 0; k < p.size(); ++k) {
    p[k] = 1e6 * (1.0 - mesh.xy[2 * k]);
  }
  Shapes discs, hexagons;
  for (int j = 0; j < 100; ++j) {
    for (int i = 0; i < 100; ++i) {
      const double x = (i + 0.5) / 100, y = (j + 0.5) / 100, r = 0.0045;
      for (Shapes* s : {&discs, &hexagons}) {
        s->x.push_back(x), s->y.push_back(y), s->radius.push_back(r);
      }
      std::vector<double> v;
      for (int k = 0; k < 6; ++k) {
        v.push_back(x + r * std::cos(std::numbers::pi * k / 3));
        v.push_back(y + 0.5 * r * std::sin(std::numbers::pi * k / 3));
      }
      hexagons.vertex.push_back(v);
    }
  }
  const auto t0 = std::chrono::steady_clock::now();
  const MeshLocator loc(mesh);
  const double setup = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("locator setup (%zu triangles): %.2f ms\n", mesh.n_triangles(), 1e3 * setup);
  for (const auto* s : {&discs, &hexagons}) {
    for (auto method :
         {PorosityMethod::Centroid, PorosityMethod::BoundingCircle, PorosityMethod::Exact}) {
      CouplingSettings cfg;
      cfg.porosity_map = method;
      const int reps = 5;
      double secs_map = 0.0, secs_force = 0.0;
      PorosityMap m;
      std::vector<double> fx, fy;
      for (int r = 0; r < reps; ++r) {
        const auto a = std::chrono::steady_clock::now();
        m = map_porosity(*s, loc, areas, cfg);
        const auto b = std::chrono::steady_clock::now();
        fluid_forces(*s, m, pressure_gradients(mesh, p), 1.0, ForceModel::Overlap, 0.7, fx, fy);
        const auto c = std::chrono::steady_clock::now();
        secs_map += std::chrono::duration<double>(b - a).count();
        secs_force += std::chrono::duration<double>(c - b).count();
      }
      const double per = (secs_map + secs_force) / reps;
      std::printf("%-8s %-15s map %.2f ms + force %.2f ms per exchange, %.2f pieces/particle, "
                  "solid_volume rel. error %.1e\n",
                  s == &discs ? "discs" : "hexagons", to_string(method), 1e3 * secs_map / reps,
                  1e3 * secs_force / reps,
                  static_cast<double>(m.part_tri.size()) / static_cast<double>(s->size()),
                  std::abs(m.mapped_area - m.totals_solid_area()) / m.totals_solid_area());
      // A generous bound (the measured cost is a few ms in Release): only a lost locator or
      // an O(N n_t) search gets near it, even in a Debug build on a busy machine.
      EXPECT_LT(per, 0.5) << to_string(method);
    }
  }
}

} // namespace
