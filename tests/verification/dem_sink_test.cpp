// The sink and the domain limit: removing bonded particles from the middle of a bonded block
// leaves a consistent bond graph and neighbour list, and the mass inventory is exact.

#include "dem/system.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

namespace {

using namespace dem;
constexpr double kR = 0.005, kRho = 2650.0; // m, kg/m^3

TEST(DemSink, RemovalKeepsBondGraphConsistentAndMassExact) {
  const int nx = 14, ny = 14;
  Particles p;
  const double h = std::sqrt(3.0) * kR;
  std::int64_t id = 0;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      // Radii vary so the masses are not all equal (an exact sum is then a real check).
      const double r = kR * (1.0 - 0.02 * ((i * 7 + j * 3) % 5));
      p.add_disc(id++, 2.0 * kR * i + (j % 2) * kR, h * j, r, kRho, 1.0);
      if (j == 1) { // the second row carries the block once the first has left
        p.inv_mass.back() = 0.0;
        p.inv_inertia.back() = 0.0;
      }
    }
  }
  const double cx = 2.0 * kR * (nx / 2), cy = h * (ny / 2);
  std::size_t n_cut = 0;
  for (std::size_t k = 0; k < p.size(); ++k) {
    n_cut += std::hypot(p.x[k] - cx, p.y[k] - cy) < 1.5 * kR + p.radius[k];
  }
  ContactLaw law;
  law.kn = 1.0e6;
  Settings st;
  st.local_damping = 0.2;
  st.gravity_y = -9.81;
  System s(std::move(p), {}, Domain{-1, 1, -1, 1, false, false}, law, st);
  BondLaw b;
  b.kn = 1.0e6;
  b.kt = 1.0e6;
  b.kr = 1.0e6 * kR * kR;
  b.tensile_strength = 5.0; // N: weak, so gravity breaks some bonds near the hole
  b.shear_strength = 5.0;
  b.gap_tolerance = 0.2 * kR; // bridges the smaller radii (down to 0.92 kR)
  s.set_bond_law(b);
  Sink sink;
  sink.enabled = true;
  sink.x = cx;
  sink.y = cy;
  sink.radius = 1.5 * kR;
  DomainLimit limit; // cuts off the bottom row: it leaves the domain at once
  limit.kind = DomainLimit::Kind::Box;
  limit.xmin = -0.5;
  limit.xmax = 0.5;
  limit.ymin = 0.5 * h;
  limit.ymax = 0.5;
  s.set_sink(sink, limit);
  s.setup();
  const std::vector<Bond> initial_bonds = s.bonds().bonds;
  ASSERT_GT(initial_bonds.size(), 400u);
  const std::size_t n0 = s.n_initial();
  // The perforation is cut out at setup: the discs touching the sink at the start.
  EXPECT_EQ(n0, static_cast<std::size_t>(nx * ny) - n_cut);
  EXPECT_GT(n_cut, 0u);
  std::vector<std::pair<std::int64_t, double>> all;
  for (std::size_t k = 0; k < s.particles().size(); ++k) {
    all.emplace_back(s.particles().id[k], s.particles().mass[k]);
  }

  s.run(3000);

  const Particles& q = s.particles();
  std::set<std::int64_t> present(q.id.begin(), q.id.end());
  std::size_t n_sink = 0, n_left = 0;
  for (const Removal& r : s.removals()) {
    EXPECT_EQ(present.count(r.id), 0u) << "removed id " << r.id << " still present";
    (r.reason == RemovalReason::Sink ? n_sink : n_left)++;
  }
  EXPECT_GE(n_sink, 3u); // the rim above the hole falls in once its weak bonds break
  EXPECT_GE(n_left, static_cast<std::size_t>(nx)); // the bottom row, and what falls out
  EXPECT_EQ(n0, q.size() + n_sink + n_left);

  // The bond graph: every bond's indices point at its ids; the bonds left are the initial
  // ones between survivors, less the ones that broke (each logged).
  EXPECT_TRUE(s.bonds().consistent(q));
  std::set<std::pair<std::int64_t, std::int64_t>> now, broken;
  for (const Bond& bd : s.bonds().bonds) {
    now.insert({bd.id_i, bd.id_j});
  }
  for (const BondBreak& br : s.bonds().breaks) {
    broken.insert({br.id_i, br.id_j});
  }
  std::size_t expected = 0;
  for (const Bond& bd : initial_bonds) {
    const bool alive = present.count(bd.id_i) && present.count(bd.id_j);
    if (alive && !broken.count({bd.id_i, bd.id_j})) {
      ++expected;
      EXPECT_TRUE(now.count({bd.id_i, bd.id_j})) << bd.id_i << "-" << bd.id_j << " lost";
    }
  }
  EXPECT_EQ(now.size(), expected);
  // The neighbour list names only existing particles.
  const NeighborList& nl = s.neighbors();
  ASSERT_EQ(nl.offset.size(), q.size() + 1);
  for (std::uint32_t j : nl.other) {
    EXPECT_LT(j, q.size());
  }

  // Mass inventory: every initial particle is exactly once remaining or removed, with its
  // mass unchanged, so the sums in id order agree to the last bit.
  std::vector<std::pair<std::int64_t, double>> after;
  for (std::size_t k = 0; k < q.size(); ++k) {
    after.emplace_back(q.id[k], q.mass[k]);
  }
  for (const Removal& r : s.removals()) {
    after.emplace_back(r.id, r.mass);
  }
  std::sort(after.begin(), after.end());
  std::sort(all.begin(), all.end());
  ASSERT_EQ(after, all);
  double m_after = 0.0;
  for (const auto& [i, m] : after) {
    m_after += m;
  }
  EXPECT_EQ(m_after, s.initial_mass());
}

TEST(DemSink, SceneWithoutSinkRemovesNothing) {
  Particles p;
  p.add_disc(0, 0.0, 0.0, kR, kRho, 1.0, 1.0, 0.0);
  ContactLaw law;
  Settings st;
  st.dt = 1e-4;
  System s(std::move(p), {}, Domain{-1, 1, -1, 1, false, false}, law, st);
  s.setup();
  s.run(100);
  EXPECT_TRUE(s.removals().empty());
  EXPECT_EQ(s.particles().size(), 1u);
}

TEST(DemSink, ParticleLeavingCircleIsLogged) {
  Particles p;
  p.add_disc(0, 0.0, 0.0, kR, kRho, 1.0, 1.0, 0.0); // 1 m/s to +x
  p.add_disc(1, 0.0, 0.05, kR, kRho, 1.0);
  ContactLaw law;
  Settings st;
  st.dt = 1e-4;
  System s(std::move(p), {}, Domain{-1, 1, -1, 1, false, false}, law, st);
  DomainLimit circle;
  circle.kind = DomainLimit::Kind::Circle;
  circle.radius = 0.1;
  s.set_sink(Sink{}, circle);
  s.setup();
  s.run(2000); // 0.2 s: crosses r = 0.1 at t = 0.1 s
  ASSERT_EQ(s.removals().size(), 1u);
  const Removal& r = s.removals()[0];
  EXPECT_EQ(r.id, 0);
  EXPECT_EQ(r.reason, RemovalReason::LeftDomain);
  EXPECT_NEAR(r.time, 0.1, 1.5e-4); // the first step after the crossing
  EXPECT_EQ(s.particles().size(), 1u);
}

} // namespace
