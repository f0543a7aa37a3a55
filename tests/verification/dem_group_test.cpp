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
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      s.p.add_disc(id, 2.0 * kR * i + (j % 2) * kR, h * j, kR, kRho, 1.0);
      if (j == 0) {
        s.p.inv_mass.back() = 0.0;
        s.p.inv_inertia.back() = 0.0;
        s.base.push_back(id);
      }
      if (j == ny - 1)
        s.top.push_back(id);
      ++id;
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
    for (std::int64_t id : sc.top)
      for (std::size_t k = 0; k < q.size(); ++k)
        if (q.id[k] == id)
          out.push_back(k);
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
    if (chunk > 10 && std::abs(y - y_prev) < 1e-12)
      break;
    y_prev = y;
  }
  const Particles& q = s.particles();
  // The members' forces are their shares of (applied + contact); at rest this is ~0.
  double net_y = 0.0, base_y = 0.0;
  for (std::size_t k : members(q))
    net_y += q.fy[k];
  for (std::int64_t id : sc.base)
    for (std::size_t k = 0; k < q.size(); ++k)
      if (q.id[k] == id)
        base_y += q.fy[k];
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

} // namespace
