// Layered permeability between two pressure boundaries: flow across the layers (series) sees
// the harmonic mean, flow along them (parallel) the arithmetic mean. With layer interfaces on
// element edges the P1 solution is exact, so the effective k matches to round-off.

#include "flow/darcy_model.hpp"
#include "flow/mesh_builder.hpp"

#include <gtest/gtest.h>

namespace {

constexpr double kWidth = 1.0, kHeight = 0.5, kDp = 1.0e5, kMu = 1.0e-3, kT = 2.0;

flow::FlowConfig layered(const std::string& direction, std::vector<double> bounds,
                         std::vector<double> phi) {
  flow::FlowConfig c;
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

} // namespace
