// The threaded map (dem.threads) is bitwise the map of one thread: blocks of particles are
// mapped alone and their pieces summed in particle order afterwards, so no sum depends on how
// the blocks were shared out. Checked for every method, with discs and polygons, grains inside
// triangles, across edges, at vertices and across the mesh boundary, and for the fluid force.

#include "coupler/coupling_mesh.hpp"
#include "dem/coupling/porosity_map.hpp"
#include "map_test_mesh.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>
#include <random>

namespace {

using namespace dem::coupling;

template <class T> bool bitwise_equal(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

bool bitwise_equal(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

TEST(DemMapThreads, ThreadedMapIsBitwiseTheSerialMap) {
  // A jittered grid mesh over [0, 1]^2 of 2 * 30^2 triangles.
  const int n = 30;
  const coupler::CouplingMesh mesh = map_test::jittered_mesh(n, 1.0, 7);
  std::mt19937 rng(7);
  const auto areas = mesh.triangle_areas();
  const MeshLocator loc(mesh);
  // 5000 grains (about ten blocks of the map) of radius 0.1-0.5 h, some over the boundary
  // (centres in [-0.02, 1.02]) and overlapping each other; every fifth a hexagon.
  Shapes shapes;
  std::uniform_real_distribution<double> pos(-0.02, 1.02), rad(0.1 / n, 0.5 / n),
      angle(0.0, std::numbers::pi);
  for (int k = 0; k < 5000; ++k) {
    const double x = pos(rng), y = pos(rng), r = rad(rng);
    shapes.x.push_back(x), shapes.y.push_back(y), shapes.radius.push_back(r);
    std::vector<double> v;
    if (k % 5 == 0) {
      const double a0 = angle(rng);
      for (int q = 0; q < 6; ++q) {
        v.push_back(x + r * std::cos(a0 + std::numbers::pi * q / 3));
        v.push_back(y + r * std::sin(a0 + std::numbers::pi * q / 3));
      }
    }
    shapes.vertex.push_back(v);
  }
  std::vector<double> p(mesh.n_nodes());
  for (std::size_t k = 0; k < p.size(); ++k) {
    p[k] = 1e6 * (1.0 - mesh.xy[2 * k]) + 3e5 * mesh.xy[2 * k + 1] * mesh.xy[2 * k + 1];
  }
  const auto grad = pressure_gradients(mesh, p);

  for (auto method :
       {PorosityMethod::Centroid, PorosityMethod::BoundingCircle, PorosityMethod::Exact}) {
    SCOPED_TRACE(to_string(method));
    CouplingSettings cfg;
    cfg.porosity_map = method;
    cfg.porosity_floor = 0.05;
    cfg.threads = 1;
    const PorosityMap serial = map_porosity(shapes, loc, areas, cfg);
    std::vector<double> fx1, fy1;
    std::int64_t out1 = 0;
    const auto f1 =
        fluid_forces(shapes, serial, grad, 0.01, ForceModel::Seepage, 0.7, fx1, fy1, &out1, 1);
    // The scene must reach every branch the threads could disturb.
    EXPECT_GT(serial.n_clamped, 0);
    EXPECT_GT(serial.n_outside, 0);
    if (method != PorosityMethod::Centroid) { // many grains cross edges: several pieces each
      EXPECT_GT(serial.part_tri.size(), 3 * shapes.size() / 2);
    }
    for (int threads : {2, 3, 8}) {
      SCOPED_TRACE(threads);
      cfg.threads = threads;
      const PorosityMap m = map_porosity(shapes, loc, areas, cfg);
      EXPECT_TRUE(bitwise_equal(m.porosity, serial.porosity));
      EXPECT_TRUE(bitwise_equal(m.solid, serial.solid));
      EXPECT_TRUE(bitwise_equal(m.share, serial.share));
      EXPECT_TRUE(bitwise_equal(m.part_start, serial.part_start));
      EXPECT_TRUE(bitwise_equal(m.part_tri, serial.part_tri));
      EXPECT_TRUE(bitwise_equal(m.part_area, serial.part_area));
      EXPECT_TRUE(bitwise_equal(m.centre_tri, serial.centre_tri));
      EXPECT_TRUE(bitwise_equal(m.particle_area_in_mesh, serial.particle_area_in_mesh));
      EXPECT_TRUE(bitwise_equal(m.mapped_area, serial.mapped_area));
      EXPECT_TRUE(bitwise_equal(m.clamped_area, serial.clamped_area));
      EXPECT_TRUE(bitwise_equal(m.exact_kept_area, serial.exact_kept_area));
      EXPECT_EQ(m.n_clamped, serial.n_clamped);
      EXPECT_EQ(m.n_outside, serial.n_outside);
      std::vector<double> fx, fy;
      std::int64_t out = 0;
      const auto f =
          fluid_forces(shapes, m, grad, 0.01, ForceModel::Seepage, 0.7, fx, fy, &out, threads);
      EXPECT_TRUE(bitwise_equal(fx, fx1));
      EXPECT_TRUE(bitwise_equal(fy, fy1));
      EXPECT_TRUE(bitwise_equal(f[0], f1[0]));
      EXPECT_TRUE(bitwise_equal(f[1], f1[1]));
      EXPECT_EQ(out, out1);
    }
  }
}

} // namespace
