// Storage order is not physics: re-sorting storage by cell at every neighbour rebuild gives the
// trajectories of a run that never re-sorts (by particle id, to round-off), with bonds, a sink,
// walls and polygons; and the block-parallel kernel is bitwise independent of the thread count
// when the scene is large enough to be cut into several blocks.

#include "dem/superquadric.hpp"
#include "dem/system.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>

namespace {

using namespace dem;

ContactLaw frictional_law(double kn) {
  ContactLaw law;
  law.kn = kn;
  law.damping = DampingModel::Gamma;
  law.gamma_n = 50.0;
  law.tangential = TangentialModel::LinearHistory;
  law.kt = 2.0 / 7.0 * kn;
  law.gamma_t = 25.0;
  law.mu = 0.5;
  return law;
}

// The particles of `p` appended in a shuffled order, so that storage starts far from the
// cell order and the sorted run permutes everything at its first build.
Particles shuffled(const Particles& p, unsigned seed) {
  std::vector<std::size_t> order(p.size());
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), std::mt19937_64(seed));
  Particles q = p;
  std::vector<std::uint32_t> perm(order.begin(), order.end());
  std::vector<double> scratch;
  q.permute(perm, scratch);
  return q;
}

// Largest distance between the same particle (by id) in two runs, m.
double worst_position_gap(const System& a, const System& b) {
  const auto ib = b.particles().index_of_ids();
  double worst = 0.0;
  const Particles& pa = a.particles();
  for (std::size_t i = 0; i < pa.size(); ++i) {
    const std::size_t k = ib[static_cast<std::size_t>(pa.id[i])];
    EXPECT_LT(k, b.particles().size()) << "id " << pa.id[i] << " missing in the other run";
    if (k >= b.particles().size()) {
      continue;
    }
    worst = std::max(worst, std::hypot(pa.x[i] - b.particles().x[k], pa.y[i] - b.particles().y[k]));
  }
  return worst;
}

TEST(DemResort, BondedBlockWithSinkIsIndependentOfStorageOrder) {
  // Arrange: the bonded block of dem_sink_test (weak bonds, a sink in the middle, a domain
  // limit under the bottom row), stored in a shuffled order; one run re-sorts by cell at
  // every rebuild, the other keeps the shuffled order for good.
  constexpr double r0 = 0.005, h = 1.7320508075688772 * r0; // m
  Particles p;
  std::int64_t id = 0;
  for (int j = 0; j < 14; ++j) {
    for (int i = 0; i < 14; ++i) {
      const double r = r0 * (1.0 - 0.02 * ((i * 7 + j * 3) % 5));
      p.add_disc(id++, 2.0 * r0 * i + (j % 2) * r0, h * j, r, 2650.0, 1.0);
      if (j == 1) { // the row that holds the block once the first has left the domain
        p.inv_mass.back() = 0.0;
        p.inv_inertia.back() = 0.0;
      }
    }
  }
  ContactLaw law = frictional_law(1.0e6);
  Settings st;
  st.local_damping = 0.2;
  st.gravity_y = -9.81;
  st.skin = 0.02 * r0; // small: frequent rebuilds, each a full re-sort in the sorted run
  st.exact_dissipation = true;
  BondLaw bl;
  bl.kn = 1.0e6;
  bl.kt = 1.0e6;
  bl.kr = 1.0e6 * r0 * r0;
  bl.tensile_strength = 5.0; // N: gravity breaks bonds near the hole
  bl.shear_strength = 5.0;
  bl.gap_tolerance = 0.2 * r0;
  Sink sink{true, 2.0 * r0 * 7, h * 7, 1.5 * r0};
  DomainLimit limit;
  limit.kind = DomainLimit::Kind::Box;
  limit.xmin = -0.5;
  limit.xmax = 0.5;
  limit.ymin = 0.5 * h;
  limit.ymax = 0.5;
  const Particles start = shuffled(p, 11);
  Settings unsorted = st;
  unsorted.sort_storage = false;
  System a(start, {}, Domain{-1, 1, -1, 1, false, false}, law, st);
  System b(start, {}, Domain{-1, 1, -1, 1, false, false}, law, unsorted);
  for (System* s : {&a, &b}) {
    s->set_bond_law(bl);
    s->set_sink(sink, limit);
    s->setup();
  }
  ASSERT_EQ(a.bonds().size(), b.bonds().size());
  ASSERT_GT(a.bonds().size(), 400u);

  // Act
  a.run(1500);
  b.run(1500);

  // Assert: the storage orders really differ, the same particles went to the sink and out of
  // the domain, the same bonds broke, and the trajectories agree by id.
  ASSERT_GT(a.neighbors().n_builds(), 10u);
  std::size_t same_slot = 0;
  for (std::size_t k = 0; k < std::min(a.particles().size(), b.particles().size()); ++k) {
    same_slot += a.particles().id[k] == b.particles().id[k];
  }
  EXPECT_LT(same_slot, a.particles().size() / 4);
  ASSERT_EQ(a.removals().size(), b.removals().size());
  EXPECT_GE(a.removals().size(), 14u); // the bottom row at least
  auto ids = [](const System& s) {
    std::vector<std::int64_t> v;
    for (const Removal& r : s.removals()) {
      v.push_back(r.id);
    }
    std::sort(v.begin(), v.end());
    return v;
  };
  EXPECT_EQ(ids(a), ids(b));
  EXPECT_EQ(a.bonds().breaks.size(), b.bonds().breaks.size());
  EXPECT_GT(a.bonds().breaks.size(), 0u);
  // Only the summation order differs: round-off of 1e-18 m, amplified by 1,500 steps of
  // contact dynamics and bond breaks (measured: 6e-13 m); a history or bond tied to a storage
  // slot would part the runs by the grains' own motion (mm as the rim falls into the sink).
  EXPECT_LT(worst_position_gap(a, b), 1e-10);
  const EnergyLedger la = a.ledger(), lb = b.ledger();
  EXPECT_NEAR(la.dissipated(), lb.dissipated(), 1e-9 * la.scale());
}

TEST(DemResort, PolygonSceneIsIndependentOfStorageOrder) {
  // Arrange: superquadric polygons and discs packed side by side (bounding circles 0.02 mm
  // apart), jostling at 0.2 m/s above a floor (the polygon kernel).
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Particles p;
  p.polygons.push_back(Superquadric{1e-3, 0.7e-3, 3.0, 12, 0.0}.polygon());
  std::int64_t id = 0;
  for (int j = 0; j < 8; ++j) {
    for (int i = 0; i < 10; ++i) {
      const double x = 2.02e-3 * (i + 0.5), y = 1.01e-3 + 2.02e-3 * j;
      if ((i + j) % 2 == 0) {
        p.add_polygon(id++, 0, x, y, u(rng), 2650.0, 1e-3, 0.2 * u(rng), 0.2 * u(rng), 0.0);
      } else {
        p.add_disc(id++, x, y, 0.9e-3, 2650.0, 1e-3, 0.2 * u(rng), 0.2 * u(rng), 0.0);
      }
    }
  }
  Settings st;
  st.thickness = 1e-3;
  st.gravity_y = -9.81;
  st.dt = 2e-6;   // s, well below the polygons' critical step
  st.skin = 2e-5; // m: frequent rebuilds
  const Particles start = shuffled(p, 5);
  Settings unsorted = st;
  unsorted.sort_storage = false;
  const ContactLaw law = frictional_law(1.0e4);
  const Domain dom{0.0, 0.0202, 0.0, 0.05, true, false};
  System a(start, {Wall::line(0.0, 0.0, 0.0, 1.0)}, dom, law, st);
  System b(start, {Wall::line(0.0, 0.0, 0.0, 1.0)}, dom, law, unsorted);
  a.setup();
  b.setup();

  // Act: the grains fall, hit the floor and each other.
  a.run(3000);
  b.run(3000);

  // Assert: grains touch each other (not only the floor, which would make the sums of every
  // particle order-free), and the runs agree by id.
  ASSERT_GT(a.neighbors().n_builds(), 10u);
  std::size_t pairs = 0;
  for (const ContactRecord& c : a.contacts()) {
    pairs += c.id_j >= 0;
  }
  // Shape contacts (the records are the shapes' overlaps, not the bounding circles'): 8 at
  // the end of this scene; more than 4 says pairs are in the sums.
  EXPECT_GT(pairs, 4u);
  // Round-off of the summation order only (measured: 1.4e-15 m after 3,000 steps).
  EXPECT_LT(worst_position_gap(a, b), 1e-12);
}

// 70 x 60 jittered discs of diameter ~a (id = 70 row + column), 4,200: System cuts them into 4
// blocks. shift(row, column) moves a disc along x.
template <class Shift> Particles jittered_70x60(double a, Shift shift) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Particles p;
  std::int64_t id = 0;
  for (int j = 0; j < 60; ++j) {
    for (int i = 0; i < 70; ++i) {
      p.add_disc(id++, (i + 0.5) * a + 0.003 * a * u(rng) + shift(j, i),
                 (j + 0.5) * a + 0.003 * a * u(rng), 0.5 * a * (1.0 + 0.004 * u(rng)), 2650.0, 1e-3,
                 0.05 * u(rng), 0.05 * u(rng), 20.0 * u(rng));
    }
  }
  return p;
}

Particles jittered_70x60(double a) {
  return jittered_70x60(a, [](int, int) { return 0.0; });
}

TEST(DemResort, ManyBlocksAreBitwiseIndependentOfThreadCount) {
  // Arrange: 4,200 discs, cut into 4 blocks: pairs across block borders and across both
  // periodic seams go through the cross-block buffers.
  const double a = 1e-3;
  const Particles p = jittered_70x60(a);
  ContactLaw law = frictional_law(1.0e4);
  law.rolling = RollingModel::Constant;
  law.mu_roll = 0.01;
  Settings st;
  st.thickness = 1e-3;
  st.gravity_y = -9.81;
  st.local_damping = 0.05;
  st.exact_dissipation = true; // the dashpot history too must follow ids and blocks
  st.skin = 0.02 * a;
  st.overlap_tolerance = 0.05;
  const Domain dom{0.0, 70 * a, 0.0, 60 * a, true, true};
  std::vector<System> runs;
  for (int threads : {1, 2}) {
    Settings s = st;
    s.threads = threads;
    runs.emplace_back(p, std::vector<Wall>{}, dom, law, s);
  }

  // Act
  for (System& s : runs) {
    s.setup();
    s.run(400);
  }

  // Assert: positions, spins and the whole ledger, to the last bit.
  ASSERT_GT(runs[0].neighbors().n_builds(), 2u);
  for (std::size_t r = 1; r < runs.size(); ++r) {
    const Particles& pa = runs[0].particles();
    const Particles& pb = runs[r].particles();
    ASSERT_EQ(pa.id, pb.id); // the same sort, so the same storage order
    for (std::size_t i = 0; i < pa.size(); ++i) {
      ASSERT_EQ(pa.x[i], pb.x[i]) << "id " << pa.id[i] << ", " << runs[r].threads() << " threads";
      ASSERT_EQ(pa.y[i], pb.y[i]) << "id " << pa.id[i];
      ASSERT_EQ(pa.omega[i], pb.omega[i]) << "id " << pa.id[i];
    }
    const EnergyLedger la = runs[0].ledger(), lb = runs[r].ledger();
    EXPECT_EQ(la.elastic(), lb.elastic());
    EXPECT_EQ(la.dissipated_normal, lb.dissipated_normal);
    EXPECT_EQ(la.dissipated_tangential, lb.dissipated_tangential);
    EXPECT_EQ(la.dissipated_rolling, lb.dissipated_rolling);
    EXPECT_EQ(la.dissipated_local, lb.dissipated_local);
    EXPECT_EQ(la.external_work, lb.external_work);
  }
}

// The blow-up guard scans block by block on the team's threads (System::second_half_blocks):
// it must name the pair a one-pass scan names, the worst overlap, wherever the blocks cut.
TEST(DemResort, TheBlockwiseGuardNamesTheWorstOverlapOnAnyThreadCount) {
  // Arrange: the 4,200 discs of the test above (4 blocks) with two pairs pushed together,
  // a lesser overlap low in the packing (an early block) and the worst high up (a later one).
  const double a = 1e-3;
  const Particles p = jittered_70x60(a, [a](int row, int column) {
    if (column != 6 || (row != 10 && row != 50)) {
      return 0.0;
    }
    return row == 10 ? -0.25 * a : -0.4 * a; // ~0.5 and ~0.8 of the radius into its left neighbour
  });
  ContactLaw law = frictional_law(1.0e4);
  Settings st;
  st.thickness = 1e-3;
  st.skin = 0.02 * a;
  st.overlap_tolerance = 1.0; // the pushed pairs are the point
  st.overlap_limit = 0.3;
  st.guard_every = 1;
  const Domain dom{0.0, 70 * a, 0.0, 60 * a, true, true};
  std::vector<std::string> messages;
  for (int threads : {1, 2}) {
    Settings s = st;
    s.threads = threads;
    System sys(p, std::vector<Wall>{}, dom, law, s);
    sys.setup();
    // Act
    try {
      sys.run(5);
      ADD_FAILURE() << threads << " threads: the guard did not stop the run";
    } catch (const InstabilityError& e) {
      messages.emplace_back(e.what());
    }
  }

  // Assert: ids 3505 and 3506 (row 50) by both, at the first step's end.
  ASSERT_EQ(messages.size(), 2u);
  EXPECT_NE(messages[0].find("particles id 3505 and 3506"), std::string::npos) << messages[0];
  EXPECT_NE(messages[0].find("at step 1 "), std::string::npos) << messages[0];
  EXPECT_EQ(messages[0], messages[1]);
}

} // namespace
