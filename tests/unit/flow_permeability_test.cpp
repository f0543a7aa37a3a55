// Permeability laws: the paper's formula with the void ratio equals Kozeny-Carman, the literal
// reading differs, bounds bite and are counted, bad porosity names the triangle.

#include "flow/darcy_model.hpp"
#include "flow/flow_config.hpp"
#include "flow/mesh_builder.hpp"
#include "flow/permeability_law.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace {

TEST(FlowPermeability, PaperFormulaWithVoidRatioIsKozenyCarman) {
  flow::PermeabilityLaw law = flow::schema_defaults().permeability;
  law.coefficient = 3e-11;
  for (double phi : {0.05, 0.2, 0.35, 0.5, 0.8}) {
    const double e = phi / (1.0 - phi);
    const double paper = law.coefficient * e * e * e / (1.0 + e);
    // Two algebraically equal expressions: a few ulps apart.
    EXPECT_NEAR(law.raw(phi) / paper, 1.0, 1e-14) << phi;
  }
}

TEST(FlowPermeability, LiteralReadingUsesPorosityAsE) {
  flow::PermeabilityLaw law = flow::schema_defaults().permeability;
  law.kind = flow::PermeabilityKind::PaperLiteral;
  law.coefficient = 2e-10;
  EXPECT_DOUBLE_EQ(law.raw(0.3), 2e-10 * 0.027 / 1.3);
}

TEST(FlowPermeability, FloorAndCapBiteAndAreCounted) {
  flow::PermeabilityLaw law = flow::schema_defaults().permeability;
  law.floor = 1e-16;
  law.cap = 1e-9;
  std::vector<double> k;
  const auto rep = flow::evaluate(law, std::vector<double>{0.0, 0.3, 1.0, 1.0, 0.001}, k);
  EXPECT_EQ(rep.n_floored, 2u); // phi = 0 and phi = 0.001 (k ~ 1e-19)
  EXPECT_EQ(rep.n_capped, 2u);  // phi = 1: k = infinity
  EXPECT_DOUBLE_EQ(k[0], 1e-16);
  EXPECT_DOUBLE_EQ(k[2], 1e-9);
  EXPECT_DOUBLE_EQ(k[1], law.raw(0.3));
}

TEST(FlowPermeability, BadPorosityNamesTheTriangle) {
  flow::PermeabilityLaw law = flow::schema_defaults().permeability;
  std::vector<double> k;
  for (double bad : {std::numeric_limits<double>::quiet_NaN(), -0.1, 1.5,
                     std::numeric_limits<double>::infinity()}) {
    std::vector<double> phi(40, 0.3);
    phi[17] = bad;
    try {
      flow::evaluate(law, phi, k);
      FAIL() << "accepted porosity " << bad;
    } catch (const flow::PorosityError& e) {
      EXPECT_EQ(e.triangle(), 17u);
      EXPECT_NE(std::string(e.what()).find("triangle 17"), std::string::npos) << e.what();
    }
  }
}

TEST(FlowPermeability, ModelRejectsBadPorosityAndKeepsItsLastGoodState) {
  flow::FlowConfig c = flow::schema_defaults();
  c.boundary_pressure = {{"outer", 1.0}, {"well", 0.0}};
  c.solver.kind = "direct";
  flow::DarcyModel model(flow::make_ring_mesh(0.01, 0.1, 6, 16), c);
  model.set_porosity(std::vector<double>(model.mesh().n_triangles(), 0.3));
  model.solve();
  const auto before = model.pressure();
  std::vector<double> phi(model.mesh().n_triangles(), 0.3);
  phi[42] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(model.set_porosity(phi), flow::PorosityError);
  model.solve();
  EXPECT_EQ(model.pressure(), before);
  for (double p : model.pressure()) {
    EXPECT_TRUE(std::isfinite(p));
  }
}

TEST(FlowPermeability, ConstantLawNeedsPositiveK) {
  flow::PermeabilityLaw law = flow::schema_defaults().permeability;
  law.kind = flow::PermeabilityKind::Constant;
  law.value = 0.0;
  std::vector<double> k;
  EXPECT_THROW(flow::evaluate(law, std::vector<double>{0.3}, k), flow::PorosityError);
}

} // namespace
