// Packings with a shape distribution: the polygon fraction, the shape ranges, the polygon
// mass and inertia, and determinism for a seed.

#include "dem/packing.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace {

using namespace dem;

PackingResult mixed(std::uint64_t seed) {
  PackingSpec spec;
  spec.n = 200;
  spec.radius_min = 4e-4;
  spec.radius_max = 6e-4;
  spec.seed = seed;
  spec.settle_steps = 200; // placement is what is tested, not the settled state
  spec.polygon_fraction = 0.5;
  spec.aspect_min = 0.6;
  spec.exponent_min = 2.0;
  spec.exponent_max = 4.0;
  spec.vertices_min = 5;
  spec.vertices_max = 8;
  ContactLaw law;
  law.kn = 1e4;
  law.damping = DampingModel::Restitution;
  law.restitution = 0.3;
  Settings set;
  set.thickness = 1e-3;
  set.gravity_y = -9.81;
  const Domain dom{0.0, 0.02, 0.0, 0.04, true, false};
  return make_packing(spec, law, set, dom, {Wall::line(0.0, 0.0, 0.0, 1.0)}, 2650.0);
}

TEST(DemPolygonPacking, ShapeDistribution) {
  const PackingResult r = mixed(3);
  const Particles& p = r.particles;
  std::size_t n_poly = 0;
  for (std::size_t k = 0; k < p.size(); ++k) {
    const Polygon* poly = p.polygon_at(k);
    if (!poly) {
      EXPECT_EQ(p.shape[k], ShapeKind::Disc);
      continue;
    }
    ++n_poly;
    EXPECT_EQ(p.shape[k], ShapeKind::Polygon);
    EXPECT_GE(poly->n_vertices(), 5u);
    EXPECT_LE(poly->n_vertices(), 8u);
    // Scaled to the drawn radius, which is the bounding radius the broad phase uses.
    EXPECT_NEAR(poly->bounding_radius, p.radius[k], 1e-15);
    EXPECT_GE(p.radius[k], 4e-4 - 1e-15);
    EXPECT_LE(p.radius[k], 6e-4 + 1e-15);
    // Mass and inertia from the polygon, not the disc formulas (round-off only).
    EXPECT_NEAR(p.mass[k], 2650.0 * poly->area * 1e-3, 1e-12 * p.mass[k]);
    EXPECT_NEAR(1.0 / p.inv_inertia[k], 2650.0 * 1e-3 * poly->second_moment,
                1e-12 / p.inv_inertia[k]);
  }
  // Binomial(200, 0.5): 5 standard deviations are +-35.
  EXPECT_NEAR(static_cast<double>(n_poly), 100.0, 35.0);
}

TEST(DemPolygonPacking, SameSeedSamePacking) {
  const PackingResult a = mixed(11), b = mixed(11);
  ASSERT_EQ(a.particles.size(), b.particles.size());
  for (std::size_t k = 0; k < a.particles.size(); ++k) {
    EXPECT_EQ(a.particles.x[k], b.particles.x[k]);
    EXPECT_EQ(a.particles.theta[k], b.particles.theta[k]);
  }
}

} // namespace
