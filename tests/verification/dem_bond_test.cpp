// Tensile bonds against closed-form answers: a bonded pair breaks at its tensile and shear
// strengths, a bonded chain bends as the equivalent Timoshenko cantilever, and a bonded block
// pulled apart fails at a load that rises with the bond strength.

#include "dem/system.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace {

using namespace dem;
constexpr double kR = 0.01, kRho = 2650.0; // m, kg/m^3 (unit thickness)

ContactLaw contact_law(double kn) {
  ContactLaw law;
  law.kn = kn;
  law.tangential = TangentialModel::LinearHistory;
  law.kt = 0.5 * kn;
  law.mu = 0.5;
  return law;
}

BondLaw bond_law(double kn, double kr, double tensile, double shear) {
  BondLaw b;
  b.kn = kn;
  b.kt = kn;
  b.kr = kr;
  b.tensile_strength = tensile;
  b.shear_strength = shear;
  b.gap_tolerance = 1.0e-4;
  return b;
}

void fix(Particles& p, std::size_t k) {
  p.inv_mass[k] = 0.0;
  p.inv_inertia[k] = 0.0;
}

Domain box(double half) {
  return Domain{-half, half, -half, half, false, false};
}

// A pair, id 0 fixed at the origin and id 1 touching it on +x, pulled by a force ramped from
// 0 in direction (ux, uy) at `rate` N/s. Returns the applied force at the first break.
struct PullResult {
  double applied_at_break = 0.0; // N
  BondBreak brk{};
  bool broke = false;
};

PullResult pull_pair(System& s, double ux, double uy, double rate, int max_steps) {
  PullResult out;
  for (int k = 0; k < max_steps && !out.broke; ++k) {
    const double f = rate * (s.time() + s.dt());
    const std::size_t one = s.particles().id[0] == 1 ? 0 : 1;
    std::vector<double> fx(2, 0.0), fy(2, 0.0);
    fx[one] = f * ux;
    fy[one] = f * uy;
    s.set_external_forces(fx, fy);
    s.step();
    if (!s.bonds().breaks.empty()) {
      out.broke = true;
      out.brk = s.bonds().breaks.front();
      out.applied_at_break = f;
    }
  }
  return out;
}

System make_pair(double kr, double tensile, double shear) {
  Particles p;
  p.add_disc(0, 0.0, 0.0, kR, kRho, 1.0);
  p.add_disc(1, 2.0 * kR, 0.0, kR, kRho, 1.0);
  fix(p, 0);
  Settings st;
  st.local_damping = 0.7; // quasi-static loading: the applied force is the bond force
  System s(std::move(p), {}, box(1.0), contact_law(1.0e6), st);
  s.set_bond_law(bond_law(1.0e6, kr, tensile, shear));
  s.setup();
  return s;
}

TEST(DemBond, PairBreaksAtTensileStrengthAndLeavesNoAttraction) {
  const double strength = 1000.0; // N, the paper's weakest bond
  System s = make_pair(100.0, strength, 1.0e9);
  ASSERT_EQ(s.bonds().size(), 1u);
  const PullResult r = pull_pair(s, 1.0, 0.0, 2000.0, 200000);
  ASSERT_TRUE(r.broke);
  EXPECT_EQ(r.brk.mode, BreakMode::Tensile);
  // 0.5%: the tolerance; the ramp adds ~rate*dt per step (1e-4 N).
  EXPECT_NEAR(r.brk.force, strength, 0.005 * strength);
  EXPECT_NEAR(r.applied_at_break, strength, 0.005 * strength);
  EXPECT_EQ(s.bonds().size(), 0u);
  // Throw particle 1 back at 0: it may only be pushed away (contact), never pulled back.
  s.set_external_forces({0.0, 0.0}, {0.0, 0.0});
  Particles& p = s.particles();
  const std::size_t one = p.id[0] == 1 ? 0 : 1;
  p.vx[one] = -0.2;
  p.vy[one] = 0.0;
  s.refresh();
  bool touched = false;
  for (int k = 0; k < 20000; ++k) {
    s.step();
    const Particles& q = s.particles();
    const std::size_t i = q.id[0] == 1 ? 0 : 1;
    const double gap = std::hypot(q.x[i], q.y[i]) - 2.0 * kR;
    if (gap < 0.0) {
      touched = true;
      EXPECT_GE(q.fx[i], 0.0) << "attractive force at step " << k;
    } else {
      EXPECT_EQ(q.fx[i], 0.0) << "force across a gap of " << gap << " m at step " << k;
    }
  }
  EXPECT_TRUE(touched);
  EXPECT_GT(s.particles().vx[s.particles().id[0] == 1 ? 0 : 1], 0.0); // bounced off
}

TEST(DemBond, PairBreaksAtShearStrength) {
  const double strength = 500.0; // N
  System s = make_pair(100.0, 1.0e9, strength);
  const PullResult r = pull_pair(s, 0.0, 1.0, 1000.0, 400000);
  ASSERT_TRUE(r.broke);
  EXPECT_EQ(r.brk.mode, BreakMode::Shear);
  EXPECT_NEAR(r.brk.force, strength, 0.005 * strength); // 0.5%, as for tension
  // 1%: the pair's axis turns by (deflection / distance) ~ 0.03 rad, so the applied force is
  // the shear force over cos of that, plus the quasi-static lag.
  EXPECT_NEAR(r.applied_at_break, strength, 0.01 * strength);
}

TEST(DemBond, BondStiffnessSetsCriticalStep) {
  const double kn = 1.0e6;
  System soft = make_pair(0.0, 1.0, 1.0);
  Particles p;
  p.add_disc(0, 0.0, 0.0, kR, kRho, 1.0);
  p.add_disc(1, 2.0 * kR, 0.0, kR, kRho, 1.0);
  System stiff(std::move(p), {}, box(1.0), contact_law(kn), Settings{});
  stiff.set_bond_law(bond_law(100.0 * kn, 0.0, 1.0, 1.0));
  stiff.setup();
  // Contact and bond springs in parallel: normal kn + 100 kn on m / 2, shear
  // kt + 100 kn on m / 6 (translation plus rotation of both discs); the shear mode limits.
  const double m = kRho * std::numbers::pi * kR * kR;
  const double normal = 2.0 / std::sqrt(101.0 * kn / (0.5 * m));
  const double shear = 2.0 / std::sqrt(100.5 * kn / (m / 6.0));
  EXPECT_NEAR(stiff.dt_crit(), std::min(normal, shear), 1e-12 * shear); // same formula
  EXPECT_LT(shear, normal);
  EXPECT_LT(stiff.dt_crit(), soft.dt_crit() / 7.0);
}

// A straight chain of n + 1 discs (spacing l, the first clamped) bonded with rotational and
// shear springs is a discrete Timoshenko cantilever with EI = kr l and kappa G A = kt l.
TEST(DemBond, ChainCantileverMatchesBeamFormula) {
  const int n = 10;
  const double gap = 0.5e-4, l = 2.0 * kR + gap;  // m: a gap keeps the contact law out of it
  const double kr = 100.0, kt = 1.0e6, tip = 1.0; // N m/rad, N/m, N
  Particles p;
  for (int k = 0; k <= n; ++k) {
    p.add_disc(k, k * l, 0.0, kR, kRho, 1.0);
  }
  fix(p, 0);
  Settings st;
  st.local_damping = 0.8; // static answer wanted
  st.safety = 0.5;
  System s(std::move(p), {}, box(1.0), contact_law(1.0e6), st);
  BondLaw b = bond_law(1.0e6, kr, 1.0e9, 1.0e9);
  b.kt = kt;
  s.set_bond_law(b);
  s.setup();
  ASSERT_EQ(s.bonds().size(), static_cast<std::size_t>(n));
  std::vector<double> fx(n + 1, 0.0), fy(n + 1, 0.0);
  for (std::size_t k = 0; k < s.particles().size(); ++k) {
    if (s.particles().id[k] == n) {
      fy[k] = -tip;
    }
  }
  s.set_external_forces(fx, fy);
  double prev = 0.0, deflection = 0.0;
  for (int chunk = 0; chunk < 400; ++chunk) {
    s.run(2000);
    const Particles& q = s.particles();
    for (std::size_t k = 0; k < q.size(); ++k) {
      if (q.id[k] == n) {
        deflection = -q.y[k];
      }
    }
    if (chunk > 5 && std::abs(deflection - prev) < 1e-7 * deflection) {
      break;
    }
    prev = deflection;
  }
  const double length = n * l;
  const double beam = tip * length * length * length / (3.0 * kr * l) + tip * length / (kt * l);
  // 5%: the tolerance; the discrete chain differs from the beam by 1/(4 n^2) of the
  // bending part (the joints sit midway between the centres), and large-rotation effects are
  // (deflection / length)^2 ~ 1e-5.
  EXPECT_NEAR(deflection, beam, 0.05 * beam);
  const double discrete = tip * l * l * (n * n * n / 3.0 - n / 12.0) / kr + n * tip / kt;
  EXPECT_NEAR(deflection, discrete, 1e-3 * discrete); // 0.1%: same model, static convergence
  EXPECT_TRUE(s.bonds().breaks.empty());
}

// A hexagonal block, its left column clamped and its right column pulled at constant speed;
// the peak of the pulling force is the failure load.
double block_failure_load(double strength) {
  const int nx = 12, ny = 6;
  Particles p;
  std::vector<char> left, right;
  std::int64_t id = 0;
  const double r = 0.005, h = std::sqrt(3.0) * r;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      const double x = 2.0 * r * i + (j % 2) * r, y = h * j;
      p.add_disc(id++, x, y, r, kRho, 1.0);
    }
  }
  const double xmax = 2.0 * r * (nx - 1);
  std::vector<std::int64_t> pulled;
  for (std::size_t k = 0; k < p.size(); ++k) {
    if (p.x[k] < 0.5 * r) {
      fix(p, k);
    }
    if (p.x[k] > xmax - 0.5 * r) {
      fix(p, k);
      p.vx[k] = 0.01; // m/s, slow against the block's wave transit time (~2e-4 s)
      pulled.push_back(p.id[k]);
    }
  }
  Settings st;
  st.local_damping = 0.3;
  st.safety = 0.3;
  st.energy_check_every = 0; // the kinematically driven column is an unmetered energy source
  System s(std::move(p), {}, box(1.0), contact_law(1.0e8), st);
  s.set_bond_law(bond_law(1.0e8, 1.0e8 * r * r, strength, 3.0 * strength));
  s.setup();
  double peak = 0.0;
  for (int k = 0; k < 400; ++k) {
    s.run(100);
    double load = 0.0;
    const Particles& q = s.particles();
    for (std::size_t i = 0; i < q.size(); ++i) {
      if (std::find(pulled.begin(), pulled.end(), q.id[i]) != pulled.end()) {
        load -= q.fx[i];
      }
    }
    peak = std::max(peak, load);
    if (peak > 0.0 && load < 0.05 * peak && !s.bonds().breaks.empty()) {
      break; // separated
    }
  }
  return peak;
}

TEST(DemBond, BondedBlockFailureLoadRisesWithStrength) {
  const double f1 = block_failure_load(1000.0), f2 = block_failure_load(1700.0),
               f3 = block_failure_load(3000.0);
  EXPECT_GT(f1, 1000.0); // at least one bond's strength: several rows of bonds share it
  EXPECT_GT(f2, f1);
  EXPECT_GT(f3, f2);
  // Linear springs, brittle bonds: the failure load scales with the strength; 20% allows for
  // the different break sequences.
  EXPECT_NEAR(f3 / f1, 3.0, 0.6);
}

} // namespace
