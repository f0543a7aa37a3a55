// Bookkeeping under removal and re-sorting: Particles::remove keeps every array aligned, and the
// bond set follows its particles by id (indices refreshed, bonds of removed particles dropped).

#include "dem/bond_set.hpp"
#include "dem/particles.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace {

using namespace dem;

Particles row(int n) {
  Particles p;
  for (int k = 0; k < n; ++k) {
    p.add_disc(10 + k, 2.0 * k, 0.5 * k, 1.0 + 0.1 * k, 1000.0, 1.0, k, -k, 0.1 * k);
  }
  p.fx_ext.assign(p.size(), 0.0);
  p.fy_ext.assign(p.size(), 0.0);
  for (std::size_t k = 0; k < p.size(); ++k) {
    p.fx_ext[k] = 100.0 + static_cast<double>(k);
  }
  return p;
}

TEST(DemBondGraph, RemoveKeepsArraysAlignedAndOrder) {
  Particles p = row(6);
  p.remove({0, 1, 0, 0, 1, 0}); // drop ids 11 and 14
  ASSERT_EQ(p.size(), 4u);
  const std::int64_t ids[] = {10, 12, 13, 15};
  for (std::size_t k = 0; k < 4; ++k) {
    const int old = static_cast<int>(ids[k] - 10);
    EXPECT_EQ(p.id[k], ids[k]);
    EXPECT_EQ(p.x[k], 2.0 * old);
    EXPECT_EQ(p.vx[k], old);
    EXPECT_EQ(p.vy[k], -old);
    EXPECT_EQ(p.radius[k], 1.0 + 0.1 * old);
    EXPECT_EQ(p.fx_ext[k], 100.0 + old);
    EXPECT_EQ(p.fy_ext.size(), 4u);
    EXPECT_EQ(p.mass.size(), 4u);
    EXPECT_EQ(p.inv_inertia.size(), 4u);
    EXPECT_EQ(p.shape.size(), 4u);
  }
}

TEST(DemBondGraph, BondsFollowIdsThroughPermutationAndRemoval) {
  Particles p = row(5);
  BondSet b;
  b.law.kn = 1.0;
  for (std::uint32_t k = 0; k + 1 < 5; ++k) {
    b.add(p, k, k + 1); // a chain 10-11-12-13-14
  }
  ASSERT_TRUE(b.consistent(p));
  std::vector<double> scratch;
  p.permute({4, 2, 0, 3, 1}, scratch); // a re-sort
  EXPECT_FALSE(b.consistent(p));       // stale indices are detected
  EXPECT_EQ(b.refresh_indices(p), 0u);
  EXPECT_TRUE(b.consistent(p));
  std::vector<char> gone(p.size(), 0);
  for (std::size_t k = 0; k < p.size(); ++k) {
    gone[k] = p.id[k] == 12;
  }
  p.remove(gone);
  EXPECT_EQ(b.refresh_indices(p), 2u); // 11-12 and 12-13 go with 12
  EXPECT_TRUE(b.consistent(p));
  ASSERT_EQ(b.size(), 2u);
  EXPECT_EQ(b.bonds[0].id_i, 10);
  EXPECT_EQ(b.bonds[0].id_j, 11);
  EXPECT_EQ(b.bonds[1].id_i, 13);
  EXPECT_EQ(b.bonds[1].id_j, 14);
  // the rest state is kept: an unmoved pair feels no force
  double released = 0.0;
  for (auto& f : {&p.fx, &p.fy, &p.torque}) {
    f->assign(p.size(), 0.0);
  }
  EXPECT_EQ(b.add_forces(p, 0.0, 0.0, 0.0, 0.0, released), 0.0);
  for (std::size_t k = 0; k < p.size(); ++k) {
    EXPECT_EQ(p.fx[k], 0.0);
  }
}

// A bonded lattice of 150 x 150 discs (~45,000 bonds: 10 chunks) pulled about at random, so
// that bonds stretch, shear, turn and some break: the bond forces on two threads (each
// particle's bonds summed in bond order through the per-particle lists) must be the one-thread
// forces bit for bit, with the same breaks in the same order, the same energies and bonds.
TEST(DemBondGraph, BondForcesOnTwoThreadsAreTheOneThreadBits) {
  // Arrange
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int side = 150;
  const double a = 1e-3;
  Particles p;
  for (int j = 0; j < side; ++j) {
    for (int i = 0; i < side; ++i) {
      p.add_disc(j * side + i, i * a, j * a, 0.5 * a, 2650.0, 1e-3, 0.0, 0.0, 0.0);
    }
  }
  BondSet set;
  set.law = BondLaw{1e6, 1e6, 1e-3, 1e-3 * 1e6 * a, 2e-3 * 1e6 * a, 0.0}; // break near 1e-3 a
  for (int j = 0; j < side; ++j) {
    for (int i = 0; i < side; ++i) {
      const auto k = static_cast<std::uint32_t>(j * side + i);
      if (i + 1 < side) {
        set.add(p, k, k + 1);
      }
      if (j + 1 < side) {
        set.add(p, k, k + static_cast<std::uint32_t>(side));
      }
    }
  }
  for (std::size_t k = 0; k < p.size(); ++k) { // displacements ~ the breaking stretch
    p.x[k] += 2e-3 * a * u(rng);
    p.y[k] += 2e-3 * a * u(rng);
    p.theta[k] = 0.05 * u(rng);
    p.vx[k] = 1e-2 * u(rng);
    p.vy[k] = 1e-2 * u(rng);
    p.omega[k] = 10.0 * u(rng);
  }
  std::vector<Particles> state(2, p);
  std::vector<BondSet> bonds(2, set);
  std::vector<double> stored(2), released(2);

  // Act: two evaluations each (the second after the first's breaks changed the bond lists)
  for (int t = 0; t < 2; ++t) {
    for (int pass = 0; pass < 2; ++pass) {
      for (auto* f : {&state[t].fx, &state[t].fy, &state[t].torque}) {
        f->assign(p.size(), 0.5);
      }
      stored[t] =
          bonds[t].add_forces(state[t], 1e-7, 1e-7 * (pass + 1), 0.0, 0.0, released[t], t + 1);
    }
  }

  // Assert
  ASSERT_GT(bonds[0].breaks.size(), 10u);            // a test of the breaks too
  ASSERT_LT(bonds[0].breaks.size(), set.size() / 2); // and of the intact bonds' forces
  EXPECT_EQ(bonds[0].size(), bonds[1].size());
  ASSERT_EQ(bonds[0].breaks.size(), bonds[1].breaks.size());
  for (std::size_t b = 0; b < bonds[0].breaks.size(); ++b) {
    const BondBreak &x = bonds[0].breaks[b], &y = bonds[1].breaks[b];
    EXPECT_EQ(x.time, y.time);
    EXPECT_EQ(x.id_i, y.id_i);
    EXPECT_EQ(x.id_j, y.id_j);
    EXPECT_EQ(x.mode, y.mode);
    EXPECT_EQ(x.force, y.force);
  }
  for (std::size_t b = 0; b < bonds[0].size(); ++b) {
    EXPECT_EQ(bonds[0].bonds[b].id_i, bonds[1].bonds[b].id_i);
    EXPECT_EQ(bonds[0].bonds[b].shear, bonds[1].bonds[b].shear);
  }
  EXPECT_EQ(stored[0], stored[1]);
  EXPECT_EQ(released[0], released[1]);
  double fmax = 0.0;
  for (std::size_t k = 0; k < p.size(); ++k) {
    ASSERT_EQ(state[0].fx[k], state[1].fx[k]) << "particle " << k;
    ASSERT_EQ(state[0].fy[k], state[1].fy[k]) << "particle " << k;
    ASSERT_EQ(state[0].torque[k], state[1].torque[k]) << "particle " << k;
    fmax = std::max(fmax, std::abs(state[0].fx[k] - 0.5));
  }
  EXPECT_GT(fmax, 0.1 * set.law.tensile_strength); // the bonds pulled
}

} // namespace
