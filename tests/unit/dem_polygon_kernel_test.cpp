// The polygon-scene kernel against the disc kernel: on the disc pairs of a scene it must give
// the disc kernel's forces, a disc-only scene must not depend on polygon code at all, and a
// polygon scene is bitwise the same on any number of threads.

#include "dem/superquadric.hpp"
#include "dem/system.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace {

using namespace dem;

Particles disc_lattice(std::uint64_t seed) {
  // A jittered, slightly compressed square lattice: many overlapping pairs, moving.
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Particles p;
  std::int64_t id = 0;
  for (int i = 0; i < 12; ++i) {
    for (int j = 0; j < 12; ++j) {
      p.add_disc(id++, 0.01 + i * 1.9e-3 + 5e-5 * u(rng), 0.01 + j * 1.9e-3 + 5e-5 * u(rng), 1e-3,
                 2650.0, 1e-3, 0.01 * u(rng), 0.01 * u(rng), 5.0 * u(rng));
    }
  }
  return p;
}

ContactLaw frictional_law() {
  ContactLaw law;
  law.kn = 1e4;
  law.damping = DampingModel::Restitution;
  law.restitution = 0.5;
  law.tangential = TangentialModel::LinearHistory;
  law.kt = 0.5e4;
  law.mu = 0.4;
  return law;
}

TEST(DemPolygonKernel, DiscPairsMatchTheDiscKernel) {
  const ContactLaw law = frictional_law();
  Settings set;
  set.thickness = 1e-3;
  set.gravity_y = -9.81;
  set.overlap_tolerance = 0.2;
  set.dt = 1e-6; // s, fixed: the polygon's lower mass would otherwise change dt_crit
  const Domain dom{0.0, 0.1, 0.0, 0.1, false, false};
  const std::vector<Wall> walls{Wall::line(0.0, 0.00905, 0.0, 1.0)};
  Particles discs = disc_lattice(5);
  Particles mixed = discs;
  // One polygon far from everything switches the scene to the polygon kernel.
  mixed.polygons.push_back(Superquadric{1e-3, 0.7e-3, 3.0, 7, 0.0}.polygon());
  mixed.add_polygon(1000, 0, 0.09, 0.09, 0.2, 2650.0, 1e-3);
  System a(std::move(discs), walls, dom, law, set), b(std::move(mixed), walls, dom, law, set);
  a.setup();
  b.setup();
  ASSERT_EQ(a.dt(), b.dt());
  // 50 steps: the tangential history builds up and some pairs open or close.
  for (int k = 0; k < 50; ++k) {
    a.step();
    b.step();
  }
  const auto ia = a.particles().index_of_ids(), ib = b.particles().index_of_ids();
  double scale = 0.0;
  for (std::int64_t id = 0; id < 144; ++id) {
    scale = std::max(scale, std::abs(a.particles().fy[ia[static_cast<std::size_t>(id)]]));
  }
  ASSERT_GT(scale, 0.0);
  for (std::int64_t id = 0; id < 144; ++id) {
    const std::size_t i = ia[static_cast<std::size_t>(id)], j = ib[static_cast<std::size_t>(id)];
    // Summation order differs (the disc kernel sums a particle's own entries first): round-off.
    EXPECT_NEAR(a.particles().fx[i], b.particles().fx[j], 1e-9 * scale) << id;
    EXPECT_NEAR(a.particles().fy[i], b.particles().fy[j], 1e-9 * scale) << id;
    EXPECT_NEAR(a.particles().torque[i], b.particles().torque[j], 1e-9 * scale * 1e-3) << id;
  }
}

TEST(DemPolygonKernel, PolygonSceneIsBitwiseTheSameOnOneThreadAndOnTwo) {
  // Superquadric grains of several shapes with discs among them, against a floor and walls,
  // falling and colliding: 22 x 14 = 308 grains, five chunks of the kernel's 64, and wall
  // entries in chunks of their own.
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Particles p;
  p.polygons.push_back(Superquadric{1e-3, 0.7e-3, 3.0, 7, 0.0}.polygon());
  p.polygons.push_back(Superquadric{0.9e-3, 0.9e-3, 2.0, 6, 0.3}.polygon());
  p.polygons.push_back(Superquadric{1e-3, 0.6e-3, 8.0, 4, 0.0}.polygon());
  std::int64_t id = 0;
  for (int i = 0; i < 22; ++i) {
    for (int j = 0; j < 14; ++j) {
      const double x = 1.5e-3 + i * 1.95e-3 + 2e-4 * u(rng), y = 1.2e-3 + j * 1.95e-3;
      if ((i + 3 * j) % 5 == 0) {
        p.add_disc(id++, x, y, 0.8e-3, 2650.0, 1e-3, 0.02 * u(rng), 0.02 * u(rng));
      } else {
        p.add_polygon(id++, static_cast<std::size_t>((i + j) % 3), x, y, 3.0 * u(rng), 2650.0, 1e-3,
                      0.02 * u(rng), 0.02 * u(rng), 5.0 * u(rng));
      }
    }
  }
  const ContactLaw law = frictional_law();
  Settings set;
  set.thickness = 1e-3;
  set.gravity_y = -1500.0; // m/s^2: the rows land on each other within the run's 5 ms
  set.overlap_tolerance = 0.5;
  const Domain dom{0.0, 0.05, 0.0, 0.1, false, false};
  const std::vector<Wall> walls{Wall::line(0.0, 0.0, 0.0, 1.0), Wall::line(0.0, 0.0, 1.0, 0.0),
                                Wall::line(0.045, 0.0, -1.0, 0.0)};
  std::vector<System> runs;
  for (int threads : {1, 2}) {
    Settings s = set;
    s.threads = threads;
    runs.emplace_back(p, walls, dom, law, s);
  }
  for (System& s : runs) {
    s.setup();
    s.run(5000); // the rows fall onto each other and the floor: contacts open and close
  }
  ASSERT_EQ(runs[1].threads(), 2);
  ASSERT_GT(runs[0].contacts().size(), 300u); // a settled heap, walls included
  const Particles &a = runs[0].particles(), &b = runs[1].particles();
  ASSERT_EQ(a.id, b.id);
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a.x[i], b.x[i]) << "id " << a.id[i];
    ASSERT_EQ(a.y[i], b.y[i]) << "id " << a.id[i];
    ASSERT_EQ(a.theta[i], b.theta[i]) << "id " << a.id[i];
    ASSERT_EQ(a.omega[i], b.omega[i]) << "id " << a.id[i];
  }
  const EnergyLedger la = runs[0].ledger(), lb = runs[1].ledger();
  EXPECT_EQ(la.elastic(), lb.elastic());
  EXPECT_EQ(la.dissipated_normal, lb.dissipated_normal);
  EXPECT_EQ(la.dissipated_tangential, lb.dissipated_tangential);
  EXPECT_EQ(la.external_work, lb.external_work);
}

} // namespace
