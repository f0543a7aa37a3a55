// The fast force kernels against the plain all-pairs reference, thread-count independence,
// and contact history that follows particle ids across cell re-sorts.

#include "dem/system.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace {

using namespace dem;

// A jittered, slightly overlapping lattice of polydisperse discs with random velocities.
Particles jammed(int nx, int ny, double a, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Particles p;
  std::int64_t id = 0;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const double r = 0.5 * a * (1.0 + 0.004 * u(rng));
      p.add_disc(id++, (i + 0.5) * a + 0.003 * a * u(rng), (j + 0.5) * a + 0.003 * a * u(rng), r,
                 2650.0, 1e-3, 0.05 * u(rng), 0.05 * u(rng), 20.0 * u(rng));
    }
  }
  return p;
}

ContactLaw full_law() {
  ContactLaw law;
  law.kn = 1.0e4;
  law.damping = DampingModel::Gamma;
  law.gamma_n = 50.0;
  law.tangential = TangentialModel::LinearHistory;
  law.kt = 2.0 / 7.0 * law.kn;
  law.gamma_t = 25.0;
  law.mu = 0.5;
  law.rolling = RollingModel::Constant;
  law.mu_roll = 0.01;
  return law;
}

System make(bool periodic, int threads, const ContactLaw& law,
            Settings::PairPass pass = Settings::PairPass::Auto, bool exact = false) {
  const double a = 1e-3;
  Settings set;
  set.pair_pass = pass;
  set.exact_dissipation = exact;
  set.thickness = 1e-3;
  set.gravity_y = -9.81;
  set.threads = threads;
  set.skin = 0.1 * a;
  set.overlap_tolerance = 0.05; // the jittered lattice overlaps up to ~2 %
  Domain d{0.0, 12 * a, 0.0, 10 * a, periodic, periodic};
  std::vector<Wall> walls;
  if (!periodic) {
    walls = {Wall::line(0, 0, 0, 1), Wall::segment(0, 10 * a, 12 * a, 10 * a)};
  }
  return System(jammed(12, 10, a, 7), walls, d, law, set);
}

void expect_matches_reference(System& s) {
  std::vector<double> fx, fy, tq;
  s.refresh();
  s.reference_forces(fx, fy, tq);
  const auto& p = s.particles();
  double fmax = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    fmax = std::max(fmax, std::hypot(fx[i], fy[i]));
  }
  ASSERT_GT(fmax, 0.0);
  for (std::size_t i = 0; i < p.size(); ++i) {
    // Same formulas summed in another order: round-off only.
    // Same law, other formulas (pow vs sqrt) and summation order: round-off of the contact
    // forces, which are larger than the net ones they cancel to.
    EXPECT_NEAR(p.fx[i], fx[i], 1e-9 * fmax) << "id " << p.id[i];
    EXPECT_NEAR(p.fy[i], fy[i], 1e-9 * fmax) << "id " << p.id[i];
    EXPECT_NEAR(p.torque[i], tq[i], 1e-9 * fmax * 1e-3) << "id " << p.id[i];
  }
}

TEST(DemKernel, MatchesPlainReferenceWithWalls) {
  System s = make(false, 1, full_law());
  s.setup();
  s.run(300); // build up tangential history, sliding and rolling contacts
  expect_matches_reference(s);
}

TEST(DemKernel, MatchesPlainReferencePeriodic) {
  System s = make(true, 1, full_law());
  s.setup();
  s.run(300);
  expect_matches_reference(s);
}

TEST(DemKernel, MatchesPlainReferenceHertzRestitution) {
  ContactLaw law = full_law();
  law.normal = NormalModel::Hertz;
  law.youngs_modulus = 1e8;
  law.poisson_ratio = 0.25;
  law.damping = DampingModel::Restitution;
  law.restitution = 0.4;
  law.rolling = RollingModel::None;
  System s = make(true, 1, law);
  s.setup();
  s.run(200);
  expect_matches_reference(s);
}

// Every combination of the sub-model lists (dem/contact_law.hpp), every parameter of every
// sub-model set, so a sub-model added to a list is checked without an edit here.
std::vector<ContactLaw> every_law() {
#define DEM_MODEL_VALUE(e, name) e,
  using enum NormalModel;
  const std::vector<NormalModel> normals{DEM_NORMAL_MODELS(DEM_MODEL_VALUE)};
  const std::vector<DampingModel> dampings = [] {
    using enum DampingModel;
    return std::vector<DampingModel>{DEM_DAMPING_MODELS(DEM_MODEL_VALUE)};
  }();
  const std::vector<TangentialModel> tangentials = [] {
    using enum TangentialModel;
    return std::vector<TangentialModel>{DEM_TANGENTIAL_MODELS(DEM_MODEL_VALUE)};
  }();
  const std::vector<RollingModel> rollings = [] {
    using enum RollingModel;
    return std::vector<RollingModel>{DEM_ROLLING_MODELS(DEM_MODEL_VALUE)};
  }();
#undef DEM_MODEL_VALUE
  std::vector<ContactLaw> laws;
  for (NormalModel n : normals) {
    for (DampingModel d : dampings) {
      for (TangentialModel t : tangentials) {
        for (RollingModel r : rollings) {
          ContactLaw law = full_law();
          law.youngs_modulus = 1e8;
          law.poisson_ratio = 0.25;
          law.restitution = 0.4;
          law.normal = n;
          law.damping = d;
          law.tangential = t;
          law.rolling = r;
          laws.push_back(law);
        }
      }
    }
  }
  EXPECT_EQ(laws.size(), normals.size() * dampings.size() * tangentials.size() * rollings.size());
  return laws;
}

TEST(DemKernel, EveryCombinationOfSubModelsMatchesPlainReference) {
  const std::vector<ContactLaw> laws = every_law();
  ASSERT_GE(laws.size(), 24u);
  for (std::size_t k = 0; k < laws.size(); ++k) {
    SCOPED_TRACE(laws[k].describe());
    System s = make(k % 2 == 0, 1, laws[k]);
    s.setup();
    s.run(100);
    expect_matches_reference(s);
  }
}

void expect_same_bits(const System& a, const System& b) {
  const auto& p = a.particles();
  const auto& q = b.particles();
  ASSERT_EQ(p.size(), q.size());
  const auto iq = q.index_of_ids();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const std::size_t k = iq[p.id[i]];
    EXPECT_EQ(p.x[i], q.x[k]) << "id " << p.id[i];
    EXPECT_EQ(p.y[i], q.y[k]) << "id " << p.id[i];
    EXPECT_EQ(p.vx[i], q.vx[k]) << "id " << p.id[i];
    EXPECT_EQ(p.vy[i], q.vy[k]) << "id " << p.id[i];
    EXPECT_EQ(p.omega[i], q.omega[k]) << "id " << p.id[i];
  }
  const EnergyLedger& la = a.ledger();
  const EnergyLedger& lb = b.ledger();
  EXPECT_EQ(la.kinetic, lb.kinetic);
  EXPECT_EQ(la.elastic_normal, lb.elastic_normal);
  EXPECT_EQ(la.elastic_tangential, lb.elastic_tangential);
  EXPECT_EQ(la.dissipated_normal, lb.dissipated_normal);
  EXPECT_EQ(la.dissipated_tangential, lb.dissipated_tangential);
  EXPECT_EQ(la.dissipated_rolling, lb.dissipated_rolling);
}

// The branching and the vectorised pair pass (Settings::pair_pass) are one computation: every
// combination of sub-models, with walls and periodic, with the exact dashpot booking and
// without, gives the same bits, state and energy ledger, after contacts have opened, closed
// and slid. (Fails if force_kernel.cpp is compiled with contraction or straight-line
// vectorising: the passes then differ in the last bit within a few steps.)
TEST(DemKernel, PairPassesGiveTheSameBits) {
  for (const ContactLaw& law : every_law()) {
    for (int variant = 0; variant < 4; ++variant) {
      const bool periodic = variant % 2 == 1, exact = variant >= 2;
      SCOPED_TRACE(law.describe() + (periodic ? " periodic" : " walls") +
                   (exact ? " exact dissipation" : ""));
      System a = make(periodic, 1, law, Settings::PairPass::Branching, exact);
      System b = make(periodic, 1, law, Settings::PairPass::Vectorised, exact);
      a.setup();
      b.setup();
      a.run(300);
      b.run(300);
      ASSERT_GT(a.disc_contacts(), 0u);
      expect_same_bits(a, b);
    }
  }
}

// Auto switches between the passes as its trials decide (each pass's share of the steps is
// counted) and still gives the bits of either one, on one thread and on two.
TEST(DemKernel, AutoPairPassGivesTheSameBits) {
  System one = make(true, 1, full_law(), Settings::PairPass::Branching);
  one.setup();
  one.run(1600);
  for (int threads : {1, 2}) {
    System a = make(true, threads, full_law(), Settings::PairPass::Auto);
    a.setup();
    a.run(1600);
    EXPECT_EQ(a.kernel_steps, 1600);
    EXPECT_GE(a.vectorised_steps, 16); // the four trials' vectorised steps at least
    EXPECT_LE(a.vectorised_steps, 1600 - 16);
    expect_same_bits(one, a);
  }
}

TEST(DemKernel, ResultIsBitwiseIndependentOfThreadCount) {
  System one = make(true, 1, full_law());
  System two = make(true, 2, full_law());
  one.setup();
  two.setup();
  one.run(2000);
  two.run(2000);
  ASSERT_GT(one.neighbors().n_builds(), 1u); // re-sorts happened along the way
  const auto& a = one.particles();
  const auto& b = two.particles();
  ASSERT_EQ(a.size(), b.size());
  const auto ib = b.index_of_ids();
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::size_t k = ib[a.id[i]];
    EXPECT_EQ(a.x[i], b.x[k]);
    EXPECT_EQ(a.y[i], b.y[k]);
    EXPECT_EQ(a.omega[i], b.omega[k]);
  }
}

// A small external force per particle, a function of its id (as the fluid's would be), set in
// the system's own storage order.
void set_forces_by_id(System& s) {
  const auto& p = s.particles();
  std::vector<double> fx(p.size()), fy(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) {
    fx[i] = 1e-6 * std::sin(static_cast<double>(p.id[i]));
    fy[i] = 1e-6 * std::cos(static_cast<double>(p.id[i]));
  }
  s.set_external_forces(fx, fy);
}

TEST(DemKernel, WallsAndExternalForcesAreThreadIndependentToo) {
  System one = make(false, 1, full_law());
  System two = make(false, 2, full_law());
  one.setup();
  two.setup();
  for (System* s : {&one, &two}) {
    set_forces_by_id(*s);
  }
  one.run(1500);
  two.run(1500);
  const auto ib = two.particles().index_of_ids();
  for (std::size_t i = 0; i < one.particles().size(); ++i) {
    const std::size_t k = ib[one.particles().id[i]];
    EXPECT_EQ(one.particles().x[i], two.particles().x[k]);
    EXPECT_EQ(one.particles().y[i], two.particles().y[k]);
    EXPECT_EQ(one.particles().omega[i], two.particles().omega[k]);
  }
  EXPECT_GT(one.ledger().external_work, 0.0); // gravity pulled the lattice onto the floor
}

TEST(DemKernel, HistoryFollowsIdsAcrossResort) {
  // Same scene, two skins: the small one rebuilds (and re-sorts storage) far more often. If the
  // tangential history were tied to storage slots the runs would part at the first rebuild.
  const ContactLaw law = full_law();
  System a = make(false, 1, law);
  Settings set = a.settings();
  set.skin = 2e-6;
  System b(a.particles(), a.walls(), a.domain(), law, set);
  a.setup();
  b.setup();
  a.run(300);
  b.run(300);
  ASSERT_GT(b.neighbors().n_builds(), 5 * a.neighbors().n_builds());
  const auto ib = b.particles().index_of_ids();
  double worst = 0.0;
  for (std::size_t i = 0; i < a.particles().size(); ++i) {
    const std::size_t k = ib[a.particles().id[i]];
    worst = std::max(worst, std::abs(a.particles().x[i] - b.particles().x[k]));
    worst = std::max(worst, std::abs(a.particles().y[i] - b.particles().y[k]));
  }
  // Only the summation order differs: 1e-19 m of round-off, which the chaotic contact dynamics
  // amplifies ~10x per 100 steps (measured: 1e-17 m at 300 steps). A lost history would show
  // at B's first rebuild (step 2) as a tangential force error of kt * shear.
  EXPECT_LT(worst, 1e-14);
}

// run(n) keeps the state in the kernel's Body records between its steps and leaves Particles
// behind until something reads them (the lazy kick); step() never does. Both must give bitwise
// the same trajectory and ledger, across rebuilds, energy checks (which end each lazy stretch),
// external forces, and a velocity set through particles() between two runs.
TEST(DemKernel, RunKeepsTheStateOfRepeatedSteps) {
  for (const bool periodic : {true, false}) {
    System a = make(periodic, 1, full_law());
    Settings set = a.settings();
    set.energy_check_every = 7; // stretches of 6 lazy steps, and one that a run's end cuts short
    set.skin = 5e-6;            // rebuilds (and re-sorts) inside the lazy stretches
    System b(a.particles(), a.walls(), a.domain(), a.law(), set);
    System c(a.particles(), a.walls(), a.domain(), a.law(), set);
    for (System* s : {&b, &c}) {
      s->setup();
      set_forces_by_id(*s);
    }
    b.run(250);
    for (int k = 0; k < 250; ++k) {
      c.step();
    }
    // A change made between runs must reach the next run's first kick.
    b.particles().vx[3] += 0.01;
    c.particles().vx[3] += 0.01;
    b.run(150);
    for (int k = 0; k < 150; ++k) {
      c.step();
    }
    ASSERT_GT(b.neighbors().n_builds(), 2u) << "periodic " << periodic;
    ASSERT_EQ(b.neighbors().n_builds(), c.neighbors().n_builds());
    const auto& pb = b.particles();
    const auto& pc = c.particles();
    for (std::size_t i = 0; i < pb.size(); ++i) {
      ASSERT_EQ(pb.id[i], pc.id[i]); // the same rebuilds: the same storage order
      EXPECT_EQ(pb.x[i], pc.x[i]);
      EXPECT_EQ(pb.y[i], pc.y[i]);
      EXPECT_EQ(pb.vx[i], pc.vx[i]);
      EXPECT_EQ(pb.vy[i], pc.vy[i]);
      EXPECT_EQ(pb.omega[i], pc.omega[i]);
      EXPECT_EQ(pb.theta[i], pc.theta[i]);
      EXPECT_EQ(pb.fx[i], pc.fx[i]);
    }
    const EnergyLedger lb = b.ledger(), lc = c.ledger();
    EXPECT_EQ(lb.kinetic, lc.kinetic);
    EXPECT_EQ(lb.external_work, lc.external_work);
    EXPECT_EQ(lb.dissipated(), lc.dissipated());
    EXPECT_GT(lb.external_work, 0.0);
  }
}

} // namespace

// The coordination count that dem_solver prints: every touching pair once, across a periodic
// seam too, against an all-pairs count with the nearest image.
TEST(DemKernel, DiscContactsCountsEveryTouchingPairOnce) {
  for (const bool periodic : {true, false}) {
    System s = make(periodic, 1, full_law());
    s.setup();
    s.run(40);
    const Particles& p = s.particles();
    const double lx = s.domain().lx(), ly = s.domain().ly();
    std::size_t touching = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      for (std::size_t j = i + 1; j < p.size(); ++j) {
        double dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j];
        if (periodic) {
          dx -= lx * std::round(dx / lx);
          dy -= ly * std::round(dy / ly);
        }
        const double rsum = p.radius[i] + p.radius[j];
        touching += dx * dx + dy * dy < rsum * rsum ? 1 : 0;
      }
    }
    // After 40 steps of its random velocities the jittered lattice still touches along ~N of
    // its ~2 N lattice bonds: neither no pair nor every list entry, so neither would pass.
    ASSERT_GT(touching, p.size() / 2);
    ASSERT_LT(touching, s.neighbors().n_entries());
    EXPECT_EQ(s.disc_contacts(), touching) << "periodic " << periodic;
  }
}
