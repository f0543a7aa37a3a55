// Layered permeability between two pressure boundaries: flow across the layers (series) sees
// the harmonic mean, flow along them (parallel) the arithmetic mean. With layer interfaces on
// element edges the P1 solution is exact, so the effective k matches to round-off.

#include "flow/darcy_model.hpp"
#include "flow/flow_config.hpp"
#include "flow/mesh_builder.hpp"

#include <gtest/gtest.h>

#include <cstdio>

#include <algorithm>
#include <string>

namespace {

constexpr double kWidth = 1.0, kHeight = 0.5, kDp = 1.0e5, kMu = 1.0e-3, kT = 2.0;

flow::FlowConfig layered(const std::string& direction, std::vector<double> bounds,
                         std::vector<double> phi) {
  flow::FlowConfig c = flow::schema_defaults();
  c.thickness = kT;
  c.viscosity = kMu;
  c.boundary_pressure = {{"left", kDp}, {"right", 0.0}};
  c.permeability.kind = flow::PermeabilityKind::KozenyCarman;
  c.permeability.coefficient = 1e-10;
  c.porosity.source = "layers";
  c.porosity.direction = direction;
  c.porosity.bounds = std::move(bounds);
  c.porosity.values = std::move(phi);
  c.solver.kind = "direct";
  return c;
}

/// k_eff = Q mu L / (t H dp), with Q the flux out through "right".
double effective_k(const flow::FlowConfig& c) {
  flow::DarcyModel model(flow::make_rectangle_mesh(kWidth, kHeight, 20, 10), c);
  model.set_porosity(flow::initial_porosity(c, model.mesh()));
  model.solve();
  const double q = model.fluxes()[flow::find_tag(model.mesh(), "right")];
  return q * kMu * kWidth / (kT * kHeight * kDp);
}

TEST(FlowLayers, SeriesLayersGiveTheHarmonicMean) {
  const flow::FlowConfig c = layered("x", {0.0, 0.3, 0.7, 1.0}, {0.2, 0.35, 0.1});
  double resistance = 0.0;
  for (std::size_t i = 0; i < 3; ++i) {
    resistance += (c.porosity.bounds[i + 1] - c.porosity.bounds[i]) /
                  c.permeability.raw(c.porosity.values[i]);
  }
  const double expected = kWidth / resistance;
  // P1 is exact for a piecewise linear solution: only round-off remains.
  EXPECT_NEAR(effective_k(c) / expected, 1.0, 1e-10);
}

TEST(FlowLayers, ParallelLayersGiveTheArithmeticMean) {
  const flow::FlowConfig c = layered("y", {0.0, 0.2, 0.5}, {0.25, 0.4});
  double sum = 0.0;
  for (std::size_t i = 0; i < 2; ++i) {
    sum += (c.porosity.bounds[i + 1] - c.porosity.bounds[i]) *
           c.permeability.raw(c.porosity.values[i]);
  }
  const double expected = sum / kHeight;
  // As above: the exact solution is linear in x, reproduced by P1 to round-off.
  EXPECT_NEAR(effective_k(c) / expected, 1.0, 1e-10);
}

// Hard cases: a permeability contrast of 1e8 between bands, and a clogged band (phi = 0: k = 0
// before the floor), with every linear solver. In series the flux is the harmonic mean's (the
// clogged band's floor sets it); the iterative solvers must reach it too, not stall on the
// contrast.
TEST(FlowLayers, ContrastOf1e8AndACloggedBandWithEverySolver) {
  for (const std::string solver : {"direct", "cg_amg", "cg_sa", "cg_gmg", "cg_jacobi"}) {
    for (const double phi_low : {0.001, 0.0}) {
      flow::FlowConfig c = layered("x", {0.0, 0.3, 0.7, 1.0}, {0.35, phi_low, 0.35});
      c.solver.kind = solver;
      c.permeability.floor = 1e-21; // m^2: below the 1e-19 band, so only phi = 0 hits it
      const double k_hi = c.permeability.raw(0.35);
      const double k_lo = std::max(c.permeability.raw(phi_low), c.permeability.floor);
      if (phi_low > 0.0) {
        ASSERT_GT(k_hi / k_lo, 1e8); // the contrast the case asks for
      }
      const double expected = kWidth / (0.6 / k_hi + 0.4 / k_lo);
      // The direct solve to round-off. An iterative one balances the boundary fluxes (the
      // project's CG deflated by the constant vector; cg_amg going on until they balance to
      // 1e-9, DarcyModel::solve); what remains is the low band's pressure, which a residual
      // dominated by the high bands barely sees: measured 1.9e-7 / 1.4e-7 (cg_amg / cg_jacobi)
      // at 1e8 and 1.9e-5 / 1.3e-5 at the clogged band's 1e10, cg_sa and cg_gmg 3e-15 (without
      // the balance: 3.6e-4 and 3.7 %). Bounds: 10x the largest.
      const double tol = solver == "direct" ? 1e-9 : phi_low > 0.0 ? 2e-6 : 4e-4;
      const double ratio = effective_k(c) / expected;
      std::printf("%-9s phi_low %5.3f: effective k / series k - 1 = %9.2e\n", solver.c_str(),
                  phi_low, ratio - 1.0);
      EXPECT_NEAR(ratio, 1.0, tol) << solver << " phi_low " << phi_low;
    }
  }
}

} // namespace
