// Rigid boundary groups: a group pressing on an elastic (bonded) block comes to rest where the
// contact force it feels balances the applied force, and its members never separate.

#include "dem/system.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace {

using namespace dem;
constexpr double kR = 0.005, kRho = 2650.0; // m, kg/m^3

struct Scene {
  Particles p;
  std::vector<std::int64_t> base, top; // ids: clamped bottom row, the group row on top
};

// A hexagonal block nx wide, ny rows high; the last row becomes the group.
Scene hex_block(int nx, int ny) {
  Scene s;
  const double h = std::sqrt(3.0) * kR;
  std::int64_t id = 0;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      s.p.add_disc(id, 2.0 * kR * i + (j % 2) * kR, h * j, kR, kRho, 1.0);
      if (j == 0) {
        s.p.inv_mass.back() = 0.0;
        s.p.inv_inertia.back() = 0.0;
        s.base.push_back(id);
      }
      if (j == ny - 1) {
        s.top.push_back(id);
      }
      ++id;
    }
  }
  return s;
}

TEST(DemGroup, PressingGroupRestsWhereContactForceEqualsAppliedForce) {
  Scene sc = hex_block(8, 6);
  const double load = 200.0; // N, downwards
  ContactLaw law;
  law.kn = 1.0e6;
  Settings st;
  st.local_damping = 0.7; // to come to rest
  st.safety = 0.3;
  System s(std::move(sc.p), {}, Domain{-1, 1, -1, 1, false, false}, law, st);
  BondLaw b;
  b.kn = 1.0e6;
  b.kt = 1.0e6;
  b.kr = 1.0e6 * kR * kR;
  b.tensile_strength = b.shear_strength = 1.0e9; // elastic: nothing breaks
  b.gap_tolerance = 1.0e-6;
  s.set_bond_law(b);
  BoundaryGroup g;
  g.name = "top";
  g.ids = sc.top;
  g.force_x = 0.3 * load; // removed by the direction constraint
  g.force_y = -load;
  g.dir_x = 0.0;
  g.dir_y = -1.0;
  s.add_group(g);
  s.setup();
  for (const Bond& bond : s.bonds().bonds) { // group members are not bonded
    EXPECT_EQ(std::count(sc.top.begin(), sc.top.end(), bond.id_i), 0);
    EXPECT_EQ(std::count(sc.top.begin(), sc.top.end(), bond.id_j), 0);
  }
  auto members = [&](const Particles& q) {
    std::vector<std::size_t> out;
    for (std::int64_t id : sc.top) {
      for (std::size_t k = 0; k < q.size(); ++k) {
        if (q.id[k] == id) {
          out.push_back(k);
        }
      }
    }
    return out;
  };
  const Particles& q0 = s.particles();
  std::vector<std::size_t> m0 = members(q0);
  std::vector<double> rel_x, rel_y, x0;
  for (std::size_t k : m0) {
    rel_x.push_back(q0.x[k] - q0.x[m0[0]]);
    rel_y.push_back(q0.y[k] - q0.y[m0[0]]);
    x0.push_back(q0.x[k]);
  }
  double y_prev = 0.0;
  for (int chunk = 0; chunk < 300; ++chunk) {
    s.run(500);
    const Particles& q = s.particles();
    const std::vector<std::size_t> m = members(q);
    for (std::size_t a = 0; a < m.size(); ++a) {
      // One body: every member moved by the same amount, bit for bit up to rounding of x + dx.
      EXPECT_NEAR(q.x[m[a]] - q.x[m[0]], rel_x[a], 1e-12);
      EXPECT_NEAR(q.y[m[a]] - q.y[m[0]], rel_y[a], 1e-12);
      EXPECT_EQ(q.x[m[a]], x0[a]); // the direction constraint: no sideways motion at all
    }
    const double y = q.y[m[0]];
    if (chunk > 10 && std::abs(y - y_prev) < 1e-12) {
      break;
    }
    y_prev = y;
  }
  const Particles& q = s.particles();
  // The members' forces are their shares of (applied + contact); at rest this is ~0.
  double net_y = 0.0, base_y = 0.0;
  for (std::size_t k : members(q)) {
    net_y += q.fy[k];
  }
  for (std::int64_t id : sc.base) {
    for (std::size_t k = 0; k < q.size(); ++k) {
      if (q.id[k] == id) {
        base_y += q.fy[k];
      }
    }
  }
  const double contact = net_y - g.force_y; // N, the contact force the group feels
  // 1%: the tolerance.
  EXPECT_NEAR(contact, load, 0.01 * load);
  // The clamped base carries the same load (the block in equilibrium), independently.
  EXPECT_NEAR(base_y, -load, 0.01 * load);
  EXPECT_LT(q.y[members(q)[0]], y_prev + 1.0); // sanity: finite
  EXPECT_LT(q.vy[members(q)[0]] * q.vy[members(q)[0]], 1e-12);
}

TEST(DemGroup, RegionSelection) {
  Particles p;
  p.add_disc(0, 1.0, 0.0, 0.1, kRho, 1.0);  // r = 1, angle 0
  p.add_disc(1, 0.0, 1.0, 0.1, kRho, 1.0);  // r = 1, angle 90
  p.add_disc(2, -2.0, 0.0, 0.1, kRho, 1.0); // r = 2, angle 180
  p.add_disc(3, 0.7, -0.7, 0.1, kRho, 1.0); // r ~ 0.99, angle -45
  Region sector;
  sector.kind = Region::Kind::Sector;
  sector.r_min = 0.9;
  sector.r_max = 1.1;
  sector.angle_min = -1.0; // rad: straddles +x
  sector.angle_max = 1.0;
  BoundaryGroup g;
  g.select(p, sector);
  EXPECT_EQ(g.ids, (std::vector<std::int64_t>{0, 3}));
  Region ring = sector;
  ring.angle_min = 0.0;
  ring.angle_max = 2.0 * 3.141592653589793;
  g.select(p, ring);
  EXPECT_EQ(g.ids, (std::vector<std::int64_t>{0, 1, 3}));
  Region box;
  box.xmin = -3.0;
  box.xmax = 0.5;
  box.ymin = -0.5;
  box.ymax = 1.5;
  g.select(p, box);
  EXPECT_EQ(g.ids, (std::vector<std::int64_t>{1, 2}));
}

// A free group of two discs, pushed along +x by `force`, alone in the domain (no contacts):
// its velocity follows the impulse of the applied force exactly (velocity Verlet is exact for
// a force that is linear in time, up to the half-step staggering bounded below).
struct FreeGroup {
  System s;
  double mass;
};

// Particles alone in a large box, no gravity, a fixed step of 10 us.
System free_system(Particles p) {
  ContactLaw law;
  law.kn = 1.0e6;
  Settings st;
  st.dt = 1.0e-5;
  st.gravity_y = 0.0;
  return System(std::move(p), {}, Domain{-10, 10, -10, 10, false, false}, law, st);
}

FreeGroup free_group(double force, double ramp, double travel) {
  Particles p;
  p.add_disc(0, 0.0, 0.0, kR, kRho, 1.0);
  p.add_disc(1, 0.0, 3.0 * kR, kR, kRho, 1.0);
  const double mass = p.mass[0] + p.mass[1];
  System s = free_system(std::move(p));
  BoundaryGroup g;
  g.name = "pushed";
  g.ids = {0, 1};
  g.force_x = force;
  g.dir_x = 1.0;
  g.ramp_time = ramp;
  g.travel = travel;
  s.add_group(g);
  s.setup();
  return {std::move(s), mass};
}

TEST(DemGroup, RampedForceGivesTheImpulseOfALinearRamp) {
  const double force = 10.0, ramp = 2.0e-3; // N, s
  FreeGroup fg = free_group(force, ramp, 0.0);
  fg.s.run(100); // t = 1 ms, half the ramp: impulse F t^2 / (2 T)
  const double t1 = fg.s.time();
  const double v1 = fg.s.particles().vx[0];
  const double expect1 = force * t1 * t1 / (2.0 * ramp) / fg.mass;
  // The kick uses the force of the step's ends (trapezoid): exact for a linear ramp.
  EXPECT_NEAR(v1, expect1, 1e-9 * expect1);
  fg.s.run(400); // t = 5 ms: full force since 2 ms
  const double t2 = fg.s.time();
  const double expect2 = (force * ramp / 2.0 + force * (t2 - ramp)) / fg.mass;
  // One step at the ramp's corner is integrated with the trapezoid across it: an error of at
  // most F dt / (8 m) (the corner's area), against a total of ~F t / m.
  EXPECT_NEAR(fg.s.particles().vx[1], expect2, force * 1.0e-5 / fg.mass);
  EXPECT_NEAR(fg.s.groups()[0].ramp(t2), 1.0, 0.0);
  EXPECT_NEAR(fg.s.groups()[0].ramp(0.5 * ramp), 0.5, 1e-15);
}

TEST(DemGroup, StopHoldsTheGroupAfterItsTravelAndBooksTheImpact) {
  const double force = 10.0, travel = 1.0e-3; // N, m
  FreeGroup fg = free_group(force, 0.0, travel);
  fg.s.run(3000); // free flight would cover F t^2 / 2m = 0.44 m: the stop holds it at 1 mm
  const Particles& p = fg.s.particles();
  const double x0 = p.x[0] - 0.0;
  // It stops within one step's travel past the mark (v dt at impact, v = sqrt(2 F d / m)).
  const double v_impact = std::sqrt(2.0 * force * travel / fg.mass);
  EXPECT_GE(x0, travel);
  EXPECT_LE(x0, travel + 2.0 * v_impact * 1.0e-5);
  EXPECT_EQ(p.vx[0], 0.0);
  EXPECT_EQ(p.vx[1], 0.0);
  EXPECT_TRUE(fg.s.groups()[0].at_stop());
  // The kinetic energy at impact went into the dissipation ledger: the balance closes.
  const EnergyLedger l = fg.s.ledger();
  EXPECT_NEAR(l.dissipated_local, force * x0, 0.05 * force * x0);
  EXPECT_LT(std::abs(l.balance()), 1e-3 * l.scale());
}

TEST(DemGroup, TwoGroupsNeverTouchButTheirMembersTouchOthers) {
  // Three discs in a row, overlapping: 0 in group a, 1 in group b, 2 free. a and b are
  // separate rigid bodies and feel nothing of each other; 2 pushes on b.
  Particles p;
  const double d = 2.0 * kR * 0.998, overlap = 2.0 * kR - d;
  p.add_disc(0, 0.0, 0.0, kR, kRho, 1.0);
  p.add_disc(1, d, 0.0, kR, kRho, 1.0);
  p.add_disc(2, 2.0 * d, 0.0, kR, kRho, 1.0);
  ContactLaw law;
  law.kn = 1.0e6;
  Settings st;
  st.gravity_y = 0.0;
  System s(std::move(p), {}, Domain{-1, 1, -1, 1, false, false}, law, st);
  BoundaryGroup a, b;
  a.name = "left";
  a.ids = {0};
  b.name = "right";
  b.ids = {1};
  s.add_group(a);
  s.add_group(b);
  s.setup();
  const Particles& q = s.particles();
  const auto at = q.index_of_ids();
  EXPECT_EQ(q.fx[at[0]], 0.0);                       // a: nothing touches it
  EXPECT_NEAR(q.fx[at[1]], -law.kn * overlap, 1e-9); // b: pushed by 2 only
  EXPECT_NEAR(q.fx[at[2]], law.kn * overlap, 1e-9);
  std::vector<double> fx, fy, tq; // the plain all-pairs reference agrees
  s.reference_forces(fx, fy, tq);
  EXPECT_EQ(fx[at[0]], 0.0);
}

TEST(DemGroup, ReleasedSupportFallsLinearlyToZero) {
  // One disc held against a constant pull by a support that is released over 1 ms: the disc
  // starts to move only as the support lets go, and its impulse is the ramp's.
  Particles p;
  p.add_disc(0, 0.0, 0.0, kR, kRho, 1.0);
  const double m = p.mass[0], pull = 5.0, release = 1.0e-3;
  System s = free_system(std::move(p));
  s.set_external_forces({pull}, {0.0});
  ReleasedSupport sup;
  sup.ids = {0};
  sup.fx = {-pull};
  sup.fy = {0.0};
  sup.release_time = release;
  s.set_support(sup);
  s.setup();
  EXPECT_EQ(s.particles().fx[0], 0.0); // held exactly at the start
  s.run(200);                          // t = 2 ms: net force pull * t / T up to T, then pull
  const double t = s.time();
  const double expect = (pull * release / 2.0 + pull * (t - release)) / m;
  EXPECT_NEAR(s.particles().vx[0], expect, pull * 1.0e-5 / m);
  EXPECT_DOUBLE_EQ(s.support().share(0.25 * release), 0.75);
  EXPECT_EQ(s.support().share(2.0 * release), 0.0);
  const EnergyLedger l = s.ledger();
  EXPECT_LT(std::abs(l.balance()), 1e-3 * l.scale());
}

} // namespace
