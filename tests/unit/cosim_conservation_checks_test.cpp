// The conservation checks against hand-computable answers: a linear pressure field has an exact
// per-triangle gradient, so the fluid force on the solid is known in closed form.
#include "coupler/cosim/conservation_checks.hpp"

#include <gtest/gtest.h>

#include <cmath>

using namespace coupler;
using namespace coupler::cosim;

namespace {

// A 2 x 1 m rectangle split into 4 triangles (CCW) around a centre node, plus a skewed node
// so the triangles are not all alike.
CouplingMesh rectangle() {
  CouplingMesh m;
  m.xy = {0, 0, 2, 0, 2, 1, 0, 1, 0.7, 0.4};
  m.triangles = {0, 1, 4, 1, 2, 4, 2, 3, 4, 3, 0, 4};
  m.boundary_edges = {0, 1, 1, 2, 2, 3, 3, 0};
  m.edge_tags = {0, 1, 0, 1};
  m.tag_names = {"outer", "well"};
  return m;
}

std::vector<double> linear_pressure(const CouplingMesh& m, double a, double b, double c) {
  std::vector<double> p(m.n_nodes());
  for (std::size_t i = 0; i < p.size(); ++i) {
    p[i] = a * m.xy[2 * i] + b * m.xy[2 * i + 1] + c;
  }
  return p;
}

struct Fixture {
  CouplingMesh mesh = rectangle();
  std::vector<double> areas = mesh.triangle_areas();
  PorosityData porosity{{0.3, 0.5, 0.2, 0.9}, {}};
  PressureData pressure;
  WindowState state() {
    WindowState w;
    w.window = 1;
    w.mesh = &mesh;
    w.areas = &areas;
    w.porosity = &porosity;
    w.pressure = &pressure;
    return w;
  }
  const CheckResult& find(const std::vector<CheckResult>& r, const std::string& name) {
    for (const auto& x : r) {
      if (x.name == name) {
        return x;
      }
    }
    throw std::runtime_error("no check " + name);
  }
};

} // namespace

TEST(CosimConservationChecks, GradientOfLinearPressureIsExact) {
  const CouplingMesh m = rectangle();
  const auto g = pressure_gradients(m, linear_pressure(m, 3.0, -7.0, 11.0));
  ASSERT_EQ(g.size(), 4u);
  for (const auto& ge : g) {
    // A linear field is reproduced by P1 exactly: only round-off of a 2x2 solve remains.
    EXPECT_NEAR(ge[0], 3.0, 1e-13);
    EXPECT_NEAR(ge[1], -7.0, 1e-13);
  }
}

TEST(CosimConservationChecks, FluidForceIsMinusThicknessTimesSolidAreaTimesGradient) {
  Fixture f;
  const double t = 0.25;
  const auto p = linear_pressure(f.mesh, 100.0, 40.0, 5.0);
  const auto force = fluid_force_on_solid(f.mesh, f.areas, f.porosity.porosity, p, t);
  const double s = solid_area(f.areas, f.porosity.porosity);
  EXPECT_NEAR(force[0], -t * s * 100.0, 1e-11);
  EXPECT_NEAR(force[1], -t * s * 40.0, 1e-11);
}

TEST(CosimConservationChecks, SolidAreaIsSumOfOneMinusPorosityTimesArea) {
  Fixture f;
  double total = 0;
  for (double a : f.areas) {
    total += a;
  }
  EXPECT_NEAR(total, 2.0, 1e-15); // the triangles tile the 2 x 1 rectangle
  EXPECT_NEAR(solid_area(f.areas, {0, 0, 0, 0}), 2.0, 1e-15);
  EXPECT_EQ(solid_area(f.areas, {1, 1, 1, 1}), 0.0);
}

TEST(CosimConservationChecks, SolidVolumePassesWithTheDemsOwnFigureAndFailsWithAWrongOne) {
  Fixture f;
  ConservationChecks checks({{"solid_volume", {1e-12, CheckAction::Fail}}});
  f.porosity.totals["solid_area"] = solid_area(f.areas, f.porosity.porosity);
  auto r = f.find(checks.evaluate(f.state()), "solid_volume");
  EXPECT_EQ(r.status, CheckStatus::Ok);
  EXPECT_LT(r.rel_error, 1e-15);

  f.porosity.totals["solid_area"] *= 1.01;
  r = f.find(checks.evaluate(f.state()), "solid_volume");
  EXPECT_EQ(r.status, CheckStatus::Fail);
  EXPECT_NEAR(r.rel_error, 0.01 / 1.01, 1e-12);
  EXPECT_NE(ConservationChecks::first_failure(checks.evaluate(f.state())), nullptr);

  ConservationChecks warn({{"solid_volume", {1e-12, CheckAction::Warn}}});
  EXPECT_EQ(f.find(warn.evaluate(f.state()), "solid_volume").status, CheckStatus::Warn);
  EXPECT_EQ(ConservationChecks::first_failure(warn.evaluate(f.state())), nullptr);
  ConservationChecks off({{"solid_volume", {1e-12, CheckAction::Off}}});
  EXPECT_EQ(f.find(off.evaluate(f.state()), "solid_volume").status, CheckStatus::Off);
}

TEST(CosimConservationChecks, MissingFiguresAreNotAvailableNeverPassed) {
  Fixture f;
  ConservationChecks checks(
      {{"solid_volume", {1.0, CheckAction::Fail}}, {"inventory", {1.0, CheckAction::Fail}}});
  const auto r = checks.evaluate(f.state());
  EXPECT_EQ(f.find(r, "solid_volume").status, CheckStatus::NotAvailable);
  EXPECT_EQ(f.find(r, "inventory").status, CheckStatus::NotAvailable);
  EXPECT_EQ(f.find(r, "action_reaction").status, CheckStatus::NotAvailable);
  EXPECT_EQ(f.find(r, "shadow_pressure").status, CheckStatus::NotAvailable);
  EXPECT_EQ(ConservationChecks::first_failure(r), nullptr);
}

TEST(CosimConservationChecks, FluidMassBalancesAndTransientStorageClosesIt) {
  Fixture f;
  ConservationChecks checks({{"fluid_mass", {1e-12, CheckAction::Fail}}});
  f.pressure.flux = {-2.5e-3, 2.5e-3};
  EXPECT_EQ(f.find(checks.evaluate(f.state()), "fluid_mass").status, CheckStatus::Ok);

  f.pressure.flux = {-2.0e-3, 1.5e-3}; // 0.5e-3 of 2e-3 inflow missing: 25 %
  auto r = f.find(checks.evaluate(f.state()), "fluid_mass");
  EXPECT_EQ(r.status, CheckStatus::Fail);
  EXPECT_NEAR(r.rel_error, 0.25, 1e-12);

  f.pressure.stats["storage_change"] = 0.5e-3; // stored in the domain: balanced again
  r = f.find(checks.evaluate(f.state()), "fluid_mass");
  EXPECT_EQ(r.status, CheckStatus::Ok);
  EXPECT_LT(r.rel_error, 1e-12);
}

TEST(CosimConservationChecks, InventoryCountsEveryParticle) {
  Fixture f;
  ConservationChecks checks({{"inventory", {0.0, CheckAction::Fail}}});
  f.porosity.totals = {{"n_initial", 100}, {"n_particles", 90}, {"n_removed", 7}, {"n_left", 3}};
  EXPECT_EQ(f.find(checks.evaluate(f.state()), "inventory").status, CheckStatus::Ok);
  f.porosity.totals["n_left"] = 2;
  const auto r = f.find(checks.evaluate(f.state()), "inventory");
  EXPECT_EQ(r.status, CheckStatus::Fail);
  EXPECT_DOUBLE_EQ(r.rel_error, 0.01);
}

TEST(CosimConservationChecks, ActionReactionComparesWithThePreviousWindowsFields) {
  Fixture f;
  ConservationChecks checks({{"action_reaction", {1e-10, CheckAction::Fail}}});
  checks.set_thickness(0.1);
  PorosityData prev{{0.4, 0.4, 0.6, 0.1}, {}};
  PressureData prev_p;
  prev_p.pressure = linear_pressure(f.mesh, -50.0, 20.0, 0.0);
  const double s = solid_area(f.areas, prev.porosity);
  f.porosity.totals["fluid_force_x"] = -0.1 * s * -50.0;
  f.porosity.totals["fluid_force_y"] = -0.1 * s * 20.0;

  auto w = f.state();
  EXPECT_EQ(f.find(checks.evaluate(w), "action_reaction").status, CheckStatus::NotAvailable)
      << "window without a previous one";
  w.previous_porosity = &prev;
  w.previous_pressure = &prev_p;
  auto r = f.find(checks.evaluate(w), "action_reaction");
  EXPECT_EQ(r.status, CheckStatus::Ok) << r.rel_error;
  EXPECT_NEAR(r.reference_xy[0], 0.1 * s * 50.0, 1e-10);

  // totals.thickness from the DEM wins over the case's: twice the thickness, twice the force.
  f.porosity.totals["thickness"] = 0.2;
  r = f.find(checks.evaluate(w), "action_reaction");
  EXPECT_EQ(r.status, CheckStatus::Fail);
  EXPECT_NEAR(r.rel_error, 0.5, 1e-12);
}

TEST(CosimConservationChecks, ClampedSolidWarnsWhenTheFloorTakesMostOfTheSolid) {
  // The case: a floor that clamps 98.8 % of the solid away ran with solid_volume at
  // 0.0 (both sides clamp alike) and no word; clamped_solid reports the share itself.
  Fixture f;
  ConservationChecks checks; // the default: 1 %, warn
  f.porosity.totals["particle_area_in_mesh"] = 2.0;
  f.porosity.totals["clamped_area"] = 0.988 * 2.0;
  auto r = f.find(checks.evaluate(f.state()), "clamped_solid");
  EXPECT_EQ(r.status, CheckStatus::Warn);
  EXPECT_NEAR(r.rel_error, 0.988, 1e-15);
  EXPECT_EQ(ConservationChecks::first_failure(checks.evaluate(f.state())), nullptr);
  f.porosity.totals["clamped_area"] = 0.005 * 2.0; // half the stated 1 %
  EXPECT_EQ(f.find(checks.evaluate(f.state()), "clamped_solid").status, CheckStatus::Ok);
  // No grains in the mesh (all produced): nothing to clamp is ok, clamping nothing's solid is not.
  f.porosity.totals["particle_area_in_mesh"] = 0.0;
  f.porosity.totals["clamped_area"] = 0.0;
  EXPECT_EQ(f.find(checks.evaluate(f.state()), "clamped_solid").status, CheckStatus::Ok);
  f.porosity.totals["clamped_area"] = 1e-9;
  EXPECT_EQ(f.find(checks.evaluate(f.state()), "clamped_solid").status, CheckStatus::Warn);
  f.porosity.totals.clear();
  EXPECT_EQ(f.find(checks.evaluate(f.state()), "clamped_solid").status, CheckStatus::NotAvailable);
}

TEST(CosimConservationChecks, SeepageIdentityFollowsTheDemsPorosityLimit) {
  // Triangles at phi 0.3, 0.5, 0.2 (matrix) and 0.9 (above the limit 0.7): the reference is
  // -t sum_e (1 - phi_e) f(phi_e) A_e grad p, f the DEM's seepage factor.
  Fixture f;
  ConservationChecks checks({{"action_reaction", {1e-12, CheckAction::Fail}}});
  checks.set_thickness(0.1);
  PressureData prev_p;
  prev_p.pressure = linear_pressure(f.mesh, -50.0, 0.0, 0.0);
  double share = 0.0;
  for (std::size_t e = 0; e < 4; ++e) {
    const double phi = f.porosity.porosity[e];
    const double factor =
        phi <= 0.7 ? 1.0 / (1.0 - phi) : 1.0 + (1.0 / 0.3 - 1.0) * (1.0 - phi) / 0.3;
    share += (1.0 - phi) * factor * f.areas[e];
  }
  f.porosity.totals["fluid_force_x"] = -0.1 * share * -50.0;
  f.porosity.totals["fluid_force_y"] = 0.0;
  auto w = f.state();
  w.previous_porosity = &f.porosity;
  w.previous_pressure = &prev_p;
  w.fluid_force = "seepage";
  w.seepage_porosity_limit = 0.7;
  auto r = f.find(checks.evaluate(w), "action_reaction");
  EXPECT_EQ(r.status, CheckStatus::Ok) << r.rel_error;
  // Without the limit the reference is -t sum A_e grad p: the 0.9 triangle's share differs.
  w.seepage_porosity_limit.reset();
  r = f.find(checks.evaluate(w), "action_reaction");
  EXPECT_EQ(r.status, CheckStatus::Fail);
}

TEST(CosimConservationChecks, BoundaryForceHoldsWithACavity) {
  // A P1 pressure that is not linear (any nodal values: the divergence theorem is exact for
  // it), triangles in a matrix (0.3, 0.5), one above the limit 0.7 (0.9) and one empty (1):
  // the DEM's seepage total -t sum_e s_e A_e grad p_e against -t oint p n ds plus what the
  // cavity's grains do not carry.
  Fixture f;
  f.porosity.porosity = {0.3, 0.5, 1.0, 0.9};
  ConservationChecks checks({{"boundary_force", {1e-12, CheckAction::Fail}}});
  checks.set_thickness(0.1);
  PressureData prev_p;
  prev_p.pressure = {3.0, 7.0, -2.0, 5.0, 11.0};
  const auto g = pressure_gradients(f.mesh, prev_p.pressure);
  auto applied = [&](bool honour_cavity) {
    double fx = 0.0, fy = 0.0;
    for (std::size_t e = 0; e < 4; ++e) {
      const double phi = f.porosity.porosity[e];
      double share = 1.0;
      if (honour_cavity) {
        share = phi >= 1.0  ? 0.0
                : phi > 0.7 ? (1.0 - phi) * (1.0 + (1.0 / 0.3 - 1.0) * (1.0 - phi) / 0.3)
                            : 1.0;
      }
      fx -= 0.1 * share * f.areas[e] * g[e][0];
      fy -= 0.1 * share * f.areas[e] * g[e][1];
    }
    f.porosity.totals["fluid_force_x"] = fx;
    f.porosity.totals["fluid_force_y"] = fy;
  };
  auto w = f.state();
  w.previous_porosity = &f.porosity;
  w.previous_pressure = &prev_p;
  w.fluid_force = "seepage";
  w.seepage_porosity_limit = 0.7;
  applied(true);
  auto r = f.find(checks.evaluate(w), "boundary_force");
  EXPECT_EQ(r.status, CheckStatus::Ok) << r.rel_error;
  // A DEM that put the matrix share on the cavity's grains too is caught.
  applied(false);
  r = f.find(checks.evaluate(w), "boundary_force");
  EXPECT_EQ(r.status, CheckStatus::Fail) << r.rel_error;
  EXPECT_GT(r.rel_error, 1e-3);
}

TEST(CosimConservationChecks, ShadowPressureIsMaxDifferenceOverPrimaryRange) {
  Fixture f;
  ConservationChecks checks({{"shadow_pressure", {1e-3, CheckAction::Warn}}});
  f.pressure.pressure = {0, 100, 200, 300, 400};
  PressureData sh;
  sh.pressure = {0, 100, 200.2, 300, 400};
  auto w = f.state();
  w.shadow = &sh;
  auto r = f.find(checks.evaluate(w), "shadow_pressure");
  EXPECT_NEAR(r.rel_error, 0.2 / 400.0, 1e-12);
  EXPECT_EQ(r.status, CheckStatus::Ok);
  sh.pressure[4] = 401;
  r = f.find(checks.evaluate(w), "shadow_pressure");
  EXPECT_EQ(r.status, CheckStatus::Warn);
}

TEST(CosimConservationChecks, SummaryLineNamesEachCheckAndLeavesOffChecksOut) {
  Fixture f;
  ConservationChecks checks({{"solid_volume", {1e-12, CheckAction::Fail}},
                             {"shadow_pressure", {1e-3, CheckAction::Off}}});
  f.porosity.totals["solid_area"] = 1.0;
  f.pressure.flux = {-1.0, 1.0};
  const std::string line = ConservationChecks::summary(4, 0.004, checks.evaluate(f.state()));
  EXPECT_NE(line.find("window 4  t = 0.004 s"), std::string::npos) << line;
  EXPECT_NE(line.find("solid_volume"), std::string::npos) << line;
  EXPECT_NE(line.find("FAIL"), std::string::npos) << line;
  EXPECT_NE(line.find("fluid_mass 0.0e+00 ok"), std::string::npos) << line;
  EXPECT_NE(line.find("inventory n/a"), std::string::npos) << line;
  EXPECT_EQ(line.find("shadow_pressure"), std::string::npos) << line;
}

TEST(CosimConservationChecks, UnknownCheckIsRejected) {
  EXPECT_THROW(ConservationChecks({{"solid_volumes", {1.0, CheckAction::Warn}}}),
               std::invalid_argument);
}
