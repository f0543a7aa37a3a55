// Bookkeeping under removal and re-sorting: Particles::remove keeps every array aligned, and the
// bond set follows its particles by id (indices refreshed, bonds of removed particles dropped).

#include "dem/bond_set.hpp"
#include "dem/particles.hpp"

#include <gtest/gtest.h>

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

} // namespace
