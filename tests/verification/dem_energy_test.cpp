// Energy: an undamped frictionless dense packing conserves it over 1e5 steps; a damped,
// frictional one closes its ledger (kinetic + elastic = initial + work - dissipated).

#include "dem/system.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace {

using namespace dem;

// nx * ny discs of radius r0 (1.004 +- 0.003) on a hexagonal lattice of spacing a.
Particles dense(int nx, int ny, double a, double r0, double y0, unsigned seed, double v) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Particles p;
  std::int64_t id = 0;
  // A hexagonal lattice (rows 0.866 a apart): compressed, it stays put instead of buckling
  // the way a square one does, so the test measures the integrator, not a collapse.
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      p.add_disc(id++, (i + 0.25 + 0.5 * (j % 2)) * a, y0 + j * 0.866 * a,
                 r0 * (1.004 + 0.003 * u(rng)), 2650.0, 1e-3, v * u(rng), v * u(rng), 0.0);
    }
  }
  return p;
}

TEST(DemEnergy, UndampedFrictionlessPackingDoesNotDrift) {
  const double a = 1e-3;
  ContactLaw law;
  law.kn = 1.0e4;
  Settings set;
  set.thickness = 1e-3;
  set.safety = 0.1;
  set.overlap_tolerance = 0.05; // the pre-compressed lattice overlaps up to ~1.5 %
  set.threads = 1;
  System s(dense(8, 8, a, 0.5 * a, 0.433 * a, 3, 0.05), {},
           Domain{0, 8 * a, 0, 8 * 0.866 * a, true, true}, law, set);
  s.setup();
  const double e0 = s.ledger().total();
  ASSERT_GT(s.ledger().elastic(), 0.0);
  double first = 0.0, last = 0.0, worst = 0.0;
  const int n = 100000, block = 10000;
  for (int k = 1; k <= n; ++k) {
    s.step();
    if (k % 10 != 0) {
      continue;
    }
    const double e = s.ledger().total();
    worst = std::max(worst, std::abs(e - e0) / e0);
    if (k <= block) {
      first += e;
    }
    if (k > n - block) {
      last += e;
    }
  }
  first /= block / 10;
  last /= block / 10;
  // Verlet at dt = 0.1 dt_crit: the measured energy wobbles by O((omega dt)^2) ~ 1 % of the
  // elastic part but has no secular trend; 0.2 % between the first and last tenth is drift.
  EXPECT_LT(worst, 0.05);
  EXPECT_LT(std::abs(last - first) / e0, 2e-3) << "first " << first << " last " << last;
}

// The frictional settling run (normal and tangential dashpots, Coulomb sliding, Cundall
// damping, gravity, a floor), at dt = safety * dt_crit; mu_roll > 0 adds a constant rolling
// torque.
System settling_run(double safety, bool exact = false, double mu_roll = 0.0) {
  const double a = 1e-3;
  ContactLaw law;
  law.kn = 1.0e4;
  law.damping = DampingModel::Gamma;
  law.gamma_n = 50.0;
  law.tangential = TangentialModel::LinearHistory;
  law.kt = 2.0 / 7.0 * law.kn;
  law.gamma_t = 25.0;
  law.mu = 0.5;
  if (mu_roll > 0.0) {
    law.rolling = RollingModel::Constant;
    law.mu_roll = mu_roll;
  }
  Settings set;
  set.thickness = 1e-3;
  set.gravity_y = -9.81;
  set.local_damping = 0.1;
  set.overlap_tolerance = 0.05;
  set.safety = safety;
  set.exact_dissipation = exact;
  set.threads = 1;
  Particles p = dense(10, 10, 1.02 * a, 0.5 * a, 0.6 * a, 5, 0.02); // gaps: it falls
  System s(std::move(p), {Wall::line(0, 0, 0, 1)}, Domain{0, 10.2 * a, 0, 0.1, true, false}, law,
           set);
  s.setup();
  s.run(static_cast<std::int64_t>(std::lround(2000.0 / safety))); // the same 20,000 steps at 0.1
  return s;
}

// The settling run's balance relative to the energy flows.
double settling_balance(double safety, EnergyLedger* out = nullptr, bool exact = false) {
  const System s = settling_run(safety, exact);
  const EnergyLedger l = s.ledger();
  if (out) {
    *out = l;
  }
  return l.balance() / l.scale();
}

TEST(DemEnergy, DampedFrictionalSettlingClosesTheLedger) {
  EnergyLedger l;
  const double fine = settling_balance(0.05, &l);
  EXPECT_GT(l.external_work, 0.0);     // the packing fell
  EXPECT_GT(l.dissipated_normal, 0.0); // every dissipation channel was used
  EXPECT_GT(l.dissipated_tangential, 0.0);
  EXPECT_GT(l.dissipated_local, 0.0);
  EXPECT_LT(l.kinetic, 1e-6 * l.scale()); // and it has settled
  // Each dissipation is charged as the integrator applies it: dashpots with the mean of the
  // last two evaluations' forces over the drift, the slider with the spring's mean force
  // over its slip, Cundall damping with the mean velocity of each kick. What is left is
  // velocity Verlet's own O(dt^2) error where contacts open and close: measured 4.4e-4 of
  // the flows at dt = 0.05 dt_crit (it was 1.5 %, at any dt, when the slider was charged its
  // capped force times the slip and the dashpots c v^2 dt; 5.5e-4 when Cundall damping was
  // charged its force times the kick's mean velocity, kick.hpp local_share).
  EXPECT_LT(std::abs(fine), 1e-3) << "balance " << l.balance() << " scale " << l.scale();
}

TEST(DemEnergy, ExactDashpotDissipationChangesOnlyTheLedgersSecondOrder) {
  // With each contact's last dashpot forces kept, dashpots are charged as Verlet applies them;
  // without, c v^2 dt overcounts by c dt (delta v)^2 / 4: second order, so the two balances
  // differ by little (measured 1.780e-3 and 1.744e-3 at 0.1 dt_crit), and both stay small.
  EnergyLedger plain, exact;
  const double b_plain = settling_balance(0.1, &plain),
               b_exact = settling_balance(0.1, &exact, true);
  EXPECT_LT(b_exact, b_plain); // the overcount made the balance look positive
  EXPECT_LT(std::abs(b_plain - b_exact), 1e-4);
  EXPECT_LT(std::abs(b_exact), 4e-3);
  // The same motion up to round-off (the two kernels are compiled apart, and the settling is
  // chaotic: the work of gravity agrees to 5e-5, measured): only the booking differs.
  EXPECT_NEAR(plain.external_work, exact.external_work, 1e-3 * plain.external_work);
  EXPECT_GT(plain.dissipated_normal, exact.dissipated_normal);
}

TEST(DemEnergy, FrictionalLedgerErrorIsTheIntegratorsSecondOrder) {
  // An accounting error would stay as dt falls; the integrator's falls as dt^2.
  const double coarse = settling_balance(0.1), fine = settling_balance(0.05);
  // Measured 1.78e-3 and 4.43e-4: a ratio of 4.0. Below 3 would mean a dt-independent part
  // of at least a third of the coarse error.
  EXPECT_GT(std::abs(coarse / fine), 3.0) << "coarse " << coarse << " fine " << fine;
  EXPECT_LT(std::abs(coarse), 4e-3); // 1.8e-3 measured
}

TEST(DemEnergy, ConstantRollingTorqueIsChargedAsVerletAppliesIt) {
  // A packing at rest with a constant rolling torque: the torque flips sign with the relative
  // rotation nearly every step, so charging M w dt with the torque just evaluated books
  // |M w| dt each step, energy the grains never had. Verlet applies the mean of the last two
  // torques over the drift, and that is what the ledger charges: at rest it is about zero.
  // The chatter flips the spin between the two kicks around each force evaluation, which the
  // Cundall damping's booking must follow too (kick.hpp local_share).
  System s = settling_run(0.05, false, 0.1);
  const EnergyLedger settled = s.ledger();
  EXPECT_GT(settled.dissipated_rolling, 0.0);         // the torque worked while the grains fell
  EXPECT_LT(settled.kinetic, 1e-6 * settled.scale()); // and they have settled
  s.run(40000);                                       // at rest as long again
  const EnergyLedger rest = s.ledger();
  const double booked = rest.dissipated_rolling - settled.dissipated_rolling;
  const double drift = (rest.balance() - settled.balance()) / settled.scale();
  // What the grains could still give up at rest is their kinetic energy (< 1e-6 of the flows,
  // above) and the springs' small relaxation. Measured: 3e-14 of the flows booked, the balance
  // moved 1.3e-8; charging M w dt booked 5.9e-4 and moved it 6.2e-4 (2.1e-3 in all), and
  // charging Cundall damping its force times each kick's mean velocity moved it 2.9e-5.
  EXPECT_LT(std::abs(booked), 1e-4 * settled.scale()) << "rolling booked at rest " << booked;
  EXPECT_LT(std::abs(drift), 1e-6) << "balance moved by " << drift << " of the flows at rest";
  // And over the whole run the balance is the integrator's O(dt^2), as without rolling.
  EXPECT_LT(std::abs(rest.balance() / rest.scale()), 1e-3);
}

} // namespace
