// Reading [flow] through the schema-driven case reader: defaults (the schema's), values, and
// errors that name the file, the line, the key and the value.

#include "flow/flow_config.hpp"

#include <gtest/gtest.h>

namespace {

std::string error_of(const std::string& text) {
  try {
    flow::parse_flow_config("schema = 1\n[case]\nname = \"t\"\n[coupling]\nwindows = 1\n" + text,
                            "bad.toml", ".");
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
  const auto c = flow::parse_flow_config("schema = 1\n[case]\nname = \"t\"\n[coupling]\nwindows = "
                                         "1\n[flow.boundary.well]\npressure = 0.0\n",
                                         "c.toml", ".");
  EXPECT_DOUBLE_EQ(c.thickness, 1.0);
  EXPECT_DOUBLE_EQ(c.viscosity, 1e-3);
  EXPECT_EQ(c.solver.kind, "auto");
  EXPECT_EQ(c.dirichlet_tags(), std::vector<std::string>{"well"});
}

TEST(FlowConfig, ErrorsNameFileKeyAndValue) {
  const std::string unknown =
      error_of("[flow]\nthicknes = 1.0\n[flow.boundary.well]\npressure = 0\n");
  EXPECT_NE(unknown.find("bad.toml:7"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("'flow.thicknes'"), std::string::npos) << unknown;

  const std::string negative =
      error_of("[flow]\nviscosity = -1.0\n[flow.boundary.well]\npressure = 0\n");
  EXPECT_NE(negative.find("bad.toml:7: key 'flow.viscosity'"), std::string::npos) << negative;
  EXPECT_NE(negative.find("got -1.0"), std::string::npos) << negative;

  const std::string choice =
      error_of("[flow.solver]\ntype = \"lu\"\n[flow.boundary.well]\npressure = 0\n");
  EXPECT_NE(choice.find("key 'flow.solver.type'"), std::string::npos) << choice;
  EXPECT_NE(choice.find("got \"lu\""), std::string::npos) << choice;

  EXPECT_NE(error_of("[flow]\nthickness = 1.0\n").find("no boundary holds a pressure"),
            std::string::npos);
  const std::string layers = error_of("[flow.porosity]\nsource = \"layers\"\nbounds = [0.0, 1.0]\n"
                                      "values = [0.1, 0.2]\n[flow.boundary.well]\npressure = 0\n");
  EXPECT_NE(layers.find("flow.porosity.bounds"), std::string::npos) << layers;
}

} // namespace

#include "coupler/case_file.hpp"

namespace {

// The shared case reader validates the same files against coupler/case/schema/flow.toml.
TEST(FlowConfig, CasesPassTheSchemaReader) {
  for (const char* name : {"radial_well", "layered"}) {
    const std::string file = std::string(SANDCOSIM_SOURCE_DIR) + "/cases/" + name + "/case.toml";
    EXPECT_NO_THROW(coupler::Case::load(file)) << file;
    const auto c = coupler::Case::load(file);
    EXPECT_EQ(c.get_string("flow.solver.type"), flow::read_flow_config(file).solver.kind);
  }
}

} // namespace

#include "flow/flow_output.hpp"
#include "flow/mesh_builder.hpp"

#include <filesystem>

namespace {

// Standalone porosity from HDF5: flow.h5's own /porosity dataset read back, and a dataset of
// the wrong length rejected with the file, key and counts.
TEST(FlowConfig, PorosityFromHdf5RoundTripsAndChecksItsLength) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("flow_config_h5_" + std::to_string(::getpid()));
  const auto mesh = flow::make_rectangle_mesh(1.0, 1.0, 3, 2);
  flow::FlowFields f;
  for (std::size_t e = 0; e < mesh.n_triangles(); ++e) {
    f.porosity.push_back(0.1 + 0.01 * static_cast<double>(e));
  }
  f.pressure.assign(mesh.n_nodes(), 0.0);
  flow::write_flow_output(dir, mesh, f);
  ASSERT_TRUE(std::filesystem::exists(dir / "flow.xdmf"));

  const auto c = flow::parse_flow_config("schema = 1\n[case]\nname = \"t\"\n[coupling]\nwindows = "
                                         "1\n[flow.porosity]\nsource = \"hdf5\"\nfile = "
                                         "\"flow.h5\"\n[flow.boundary.left]\npressure = 0\n",
                                         "c.toml", dir);
  EXPECT_EQ(flow::initial_porosity(c, mesh), f.porosity);

  const auto bigger = flow::make_rectangle_mesh(1.0, 1.0, 4, 2);
  try {
    flow::initial_porosity(c, bigger);
    FAIL() << "accepted a porosity of the wrong length";
  } catch (const flow::ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("flow.porosity.file"), std::string::npos) << what;
    EXPECT_NE(what.find("12 values"), std::string::npos) << what;
    EXPECT_NE(what.find("16 triangles"), std::string::npos) << what;
  }
  std::filesystem::remove_all(dir);
}

} // namespace
