// Reading [flow]: defaults, values, and errors that name the file, the key and the value.

#include "flow/flow_config.hpp"

#include <gtest/gtest.h>

namespace {

std::string error_of(const std::string& text) {
  try {
    flow::parse_flow_config(text, "bad.toml", ".");
  } catch (const flow::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(FlowConfig, ReadsTheRadialWellCase) {
  const auto c = flow::read_flow_config(SANDCOSIM_SOURCE_DIR "/cases/radial_well/case.toml");
  EXPECT_EQ(c.mesh.kind, "perforation");
  EXPECT_DOUBLE_EQ(c.mesh.perforation.well_radius, 0.01);
  EXPECT_DOUBLE_EQ(c.boundary_pressure.at("outer"), 1.0e6);
  EXPECT_EQ(c.permeability.kind, flow::PermeabilityKind::KozenyCarman);
  EXPECT_EQ(c.solver.kind, "auto");
}

TEST(FlowConfig, DefaultsWhenKeysAreAbsent) {
  const auto c = flow::parse_flow_config("[flow.boundary.well]\npressure = 0.0\n", "c.toml", ".");
  EXPECT_DOUBLE_EQ(c.thickness, 1.0);
  EXPECT_DOUBLE_EQ(c.viscosity, 1e-3);
  EXPECT_EQ(c.solver.kind, "auto");
  EXPECT_EQ(c.dirichlet_tags(), std::vector<std::string>{"well"});
}

TEST(FlowConfig, ErrorsNameFileKeyAndValue) {
  const std::string unknown =
      error_of("[flow]\nthicknes = 1.0\n[flow.boundary.well]\npressure = 0\n");
  EXPECT_NE(unknown.find("bad.toml:2"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("'flow.thicknes'"), std::string::npos) << unknown;

  const std::string negative =
      error_of("[flow]\nviscosity = -1.0\n[flow.boundary.well]\npressure = 0\n");
  EXPECT_NE(negative.find("'flow.viscosity' = -1.0"), std::string::npos) << negative;

  const std::string choice =
      error_of("[flow.solver]\ntype = \"lu\"\n[flow.boundary.well]\npressure = 0\n");
  EXPECT_NE(choice.find("'flow.solver.type' = "), std::string::npos) << choice;
  EXPECT_NE(choice.find("lu"), std::string::npos) << choice;

  EXPECT_NE(error_of("[flow]\nthickness = 1.0\n").find("no boundary holds a pressure"),
            std::string::npos);
  const std::string layers = error_of("[flow.porosity]\nsource = \"layers\"\nbounds = [0.0, 1.0]\n"
                                      "values = [0.1, 0.2]\n[flow.boundary.well]\npressure = 0\n");
  EXPECT_NE(layers.find("flow.porosity.bounds"), std::string::npos) << layers;
}

} // namespace

#include "coupler/case_file.hpp"

namespace {

// The shared case reader validates the same files against coupler/schema/flow.toml.
TEST(FlowConfig, CasesPassTheSchemaReader) {
  for (const char* name : {"radial_well", "layered"}) {
    const std::string file = std::string(SANDCOSIM_SOURCE_DIR) + "/cases/" + name + "/case.toml";
    EXPECT_NO_THROW(coupler::Case::load(file)) << file;
    const auto c = coupler::Case::load(file);
    EXPECT_EQ(c.get_string("flow.solver.type"), flow::read_flow_config(file).solver.kind);
  }
}

} // namespace
