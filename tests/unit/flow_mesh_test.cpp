// Meshes: generated perforation geometry (tags, orientation, grading, .msh round trip),
// structured meshers, and every check_mesh() error with a message naming the problem.

#include "flow/darcy_model.hpp"
#include "flow/flow_config.hpp"
#include "flow/mesh_builder.hpp"
#include "flow/mesh_hierarchy.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include <cmath>
#include <filesystem>

namespace {

flow::MeshRequirements needs(std::vector<std::string> dirichlet) {
  flow::MeshRequirements r;
  r.dirichlet_tags = dirichlet;
  r.required_tags = dirichlet;
  r.source = "test mesh";
  return r;
}

std::string error_of(const coupler::CouplingMesh& m, const flow::MeshRequirements& r) {
  try {
    flow::check_mesh(m, r);
  } catch (const flow::MeshError& e) {
    return e.what();
  }
  return "";
}

TEST(FlowMesh, PerforationMeshHasTaggedBoundariesOnTheirCircles) {
  flow::PerforationSpec s = flow::schema_defaults().mesh.perforation;
  s.size_well = 0.002;
  s.size_outer = 0.01;
  const auto m = flow::generate_perforation_mesh(s);
  ASSERT_NO_THROW(flow::check_mesh(m, needs({"outer", "well"})));
  ASSERT_EQ(m.tag_names, (std::vector<std::string>{"outer", "well"}));
  for (std::size_t k = 0; k < m.edge_tags.size(); ++k) {
    const double r_expected = m.edge_tags[k] == 0 ? s.outer_radius : s.well_radius;
    for (int j = 0; j < 2; ++j) {
      const std::int32_t v = m.boundary_edges[2 * k + j];
      // gmsh places boundary nodes on the exact circle up to its own round-off.
      EXPECT_NEAR(std::hypot(m.xy[2 * v], m.xy[2 * v + 1]), r_expected, 1e-12);
    }
  }
  for (double a : flow::signed_areas(m)) {
    ASSERT_GT(a, 0.0); // counter-clockwise
  }
  // Area of the annulus up to the polygonal approximation of the circles (O(h^2)).
  double area = 0.0;
  for (double a : flow::signed_areas(m)) {
    area += a;
  }
  const double exact = M_PI * (s.outer_radius * s.outer_radius - s.well_radius * s.well_radius);
  EXPECT_NEAR(area / exact, 1.0, 5e-3);
}

TEST(FlowMesh, SquareOuterBoundaryAndMshRoundTrip) {
  const auto dir = std::filesystem::temp_directory_path() / "flow_mesh_test";
  flow::PerforationSpec s = flow::schema_defaults().mesh.perforation;
  s.outer_shape = "square";
  s.half_width = 0.05;
  s.size_well = 0.002;
  s.size_outer = 0.008;
  const auto generated = flow::generate_perforation_mesh(s, dir / "mesh.msh");
  const auto read = flow::read_msh(dir / "mesh.msh");
  EXPECT_EQ(read.triangles, generated.triangles);
  EXPECT_EQ(read.boundary_edges, generated.boundary_edges);
  EXPECT_EQ(read.tag_names, generated.tag_names);
  ASSERT_EQ(read.xy.size(), generated.xy.size());
  for (std::size_t i = 0; i < read.xy.size(); ++i) {
    // MSH 4.1 ASCII prints 16 significant digits: one unit in the last place may change.
    EXPECT_NEAR(read.xy[i], generated.xy[i], 1e-16 + 1e-15 * std::abs(generated.xy[i]));
  }
  double max_abs = 0.0;
  for (std::size_t i = 0; i < read.xy.size(); ++i) {
    max_abs = std::max(max_abs, std::abs(read.xy[i]));
  }
  EXPECT_NEAR(max_abs, 0.05, 1e-15);
  std::filesystem::remove_all(dir);
}

TEST(FlowMesh, StructuredMeshersAreValid) {
  EXPECT_NO_THROW(flow::check_mesh(flow::make_ring_mesh(0.01, 0.1, 4, 12), needs({"well"})));
  const auto r = flow::make_rectangle_mesh(2.0, 1.0, 4, 3);
  EXPECT_EQ(r.n_nodes(), 20u);
  EXPECT_EQ(r.n_triangles(), 24u);
  EXPECT_NO_THROW(flow::check_mesh(r, needs({"left", "top"})));
}

TEST(FlowMesh, InvertedTriangleIsNamed) {
  auto m = flow::make_rectangle_mesh(1.0, 1.0, 3, 3);
  std::swap(m.triangles[3 * 5 + 1], m.triangles[3 * 5 + 2]);
  EXPECT_NE(error_of(m, needs({"left"})).find("triangle 5 is inverted"), std::string::npos);
}

TEST(FlowMesh, DegenerateTriangleIsNamed) {
  auto m = flow::make_rectangle_mesh(1.0, 1.0, 3, 3);
  // Collapse triangle 7 onto a line by repeating a node.
  m.triangles[3 * 7 + 2] = m.triangles[3 * 7 + 1];
  EXPECT_NE(error_of(m, needs({"left"})).find("triangle 7 is degenerate"), std::string::npos);
}

TEST(FlowMesh, MissingBoundaryNoDirichletAndTooManyNodes) {
  const auto m = flow::make_ring_mesh(0.01, 0.1, 4, 12);
  EXPECT_NE(error_of(m, needs({"perforation"})).find("'perforation'"), std::string::npos);
  EXPECT_NE(error_of(m, needs({})).find("no boundary holds a pressure"), std::string::npos);
  auto r = needs({"well"});
  r.max_nodes = 10;
  EXPECT_NE(error_of(m, r).find("exceed flow.max_nodes = 10"), std::string::npos);
}

// An edge of the mesh's boundary that no tag covers is refused (naming how many and where the
// first is), unless the case declares such edges no-flow.
TEST(FlowMesh, BoundaryEdgesWithoutATagAreRefusedUnlessDeclaredNoFlow) {
  auto m = flow::make_rectangle_mesh(1.0, 1.0, 3, 3); // 3 edges a side
  const int top = flow::find_tag(m, "top");
  std::vector<std::int32_t> edges, tags;
  for (std::size_t k = 0; k < m.edge_tags.size(); ++k) {
    if (m.edge_tags[k] != top) {
      edges.insert(edges.end(), {m.boundary_edges[2 * k], m.boundary_edges[2 * k + 1]});
      tags.push_back(m.edge_tags[k]);
    }
  }
  m.boundary_edges = edges;
  m.edge_tags = tags;
  const std::string e = error_of(m, needs({"left"}));
  EXPECT_NE(e.find("3 boundary edges belong to no tagged boundary"), std::string::npos) << e;
  EXPECT_NE(e.find("flow.mesh.untagged_boundary"), std::string::npos) << e;
  EXPECT_NE(e.find(", 1)"), std::string::npos) << e; // the first edge lies on y = 1
  auto r = needs({"left"});
  r.allow_untagged = true;
  EXPECT_EQ(error_of(m, r), "");
  EXPECT_EQ(error_of(flow::make_rectangle_mesh(1.0, 1.0, 3, 3), needs({"left"})), "");
}

TEST(FlowMesh, BadIndicesAndMissingFile) {
  auto m = flow::make_rectangle_mesh(1.0, 1.0, 2, 2);
  m.triangles[4] = 99;
  EXPECT_NE(error_of(m, needs({"left"})).find("triangle 1 refers to node 99"), std::string::npos);
  EXPECT_THROW(flow::read_msh("/nonexistent/mesh.msh"), flow::MeshError);
}

// gmsh throws a std::string for some bad files (an element naming a node that does not
// exist): read_msh turns every failure into a MeshError naming the file and gmsh's reason.
TEST(FlowMesh, UnreadableMshFilesAreErrorsNotAborts) {
  const auto dir = std::filesystem::temp_directory_path() / "flow_mesh_bad_msh";
  std::filesystem::create_directories(dir);
  const auto missing_node = dir / "missing_node.msh";
  std::ofstream(missing_node) << "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n3\n1 0 0 0\n"
                                 "2 1 0 0\n3 0 1 0\n$EndNodes\n$Elements\n1\n1 2 2 1 1 1 2 9\n"
                                 "$EndElements\n";
  const auto garbage = dir / "garbage.msh";
  std::ofstream(garbage) << "this is not a mesh\n";
  for (const auto& f : {missing_node, garbage, dir}) {
    try {
      flow::read_msh(f);
      ADD_FAILURE() << f << " was read";
    } catch (const flow::MeshError& e) {
      EXPECT_NE(std::string(e.what()).find(f.string()), std::string::npos) << e.what();
    }
  }
  std::filesystem::remove_all(dir);
  // gmsh is left usable: a mesh generated after the failures has its triangles (gmsh 4.8
  // generated none after a failed read until it was started afresh).
  flow::PerforationSpec p = flow::schema_defaults().mesh.perforation;
  EXPECT_GT(flow::generate_perforation_mesh(p).n_triangles(), 100u);
}

// A mesh too large is refused from its configuration, before anything is allocated: a
// rectangle of 1e10 cells (it threw bad_alloc while being built), and a perforation whose
// well size asks for ~1e12 nodes (hours of gmsh).
TEST(FlowMesh, TooLargeMeshesAreRefusedBeforeTheyAreBuilt) {
  for (const char* mesh : {"kind = \"rectangle\"\nnx = 100000\nny = 100000\n",
                           "kind = \"perforation\"\nouter_radius = 1.0\nwell_radius = 0.01\n"
                           "size_well = 1.0e-6\nsize_outer = 0.1\n"}) {
    flow::FlowConfig c = flow::parse_flow_config(
        std::string("schema = 1\n[case]\nname = \"t\"\n[coupling]\nwindows = 1\n[flow.mesh]\n") +
            mesh + "[flow.boundary.outer]\npressure = 1.0\n",
        "case.toml", ".");
    try {
      flow::build_mesh(c, {});
      FAIL() << "built " << mesh;
    } catch (const flow::MeshError& e) {
      EXPECT_NE(std::string(e.what()).find("flow.max_nodes = 2000000"), std::string::npos)
          << e.what();
      EXPECT_NE(std::string(e.what()).find("nothing was built"), std::string::npos) << e.what();
    }
  }
}

// cg_gmg runs on a mesh file (and a generated mesh without refinements): the levels are then
// coarsened from the mesh itself (it used to be refused there, naming cg_amg).
TEST(FlowMesh, CgGmgOnAMeshFileCoarsensIt) {
  // Arrange: a graded perforation mesh written as a user's .msh.
  flow::PerforationSpec spec = flow::schema_defaults().mesh.perforation;
  spec.size_well = 0.0005;
  spec.size_outer = 0.005;
  const auto file = std::filesystem::temp_directory_path() / "sandcosim_flow_mesh_gmg_file.msh";
  flow::write_msh(flow::generate_perforation_mesh(spec), file);
  const flow::FlowConfig c = flow::parse_flow_config(
      "schema = 1\n[case]\nname = \"t\"\n[coupling]\nwindows = 1\n[flow.mesh]\nkind = "
      "\"file\"\nfile = \"" +
          file.string() +
          "\"\n[flow.solver]\ntype = \"cg_gmg\"\n[flow.boundary.well]\npressure = 0.0\n"
          "[flow.boundary.outer]\npressure = 1.0e6\n",
      "case.toml", ".");
  // Act
  flow::DarcyModel model(flow::build_mesh_hierarchy(c, {}), c);
  model.set_porosity(std::vector<double>(model.mesh().n_triangles(), 0.3));
  const flow::DarcySolveReport st = model.solve();
  std::filesystem::remove(file);
  // Assert: solved by cg_gmg (not refused, not swapped), to the tolerance, in a multigrid's
  // count (diagonal scaling needs hundreds here).
  EXPECT_EQ(st.solve.method, "cg_gmg");
  EXPECT_LE(st.solve.residual, c.solver.rtol);
  EXPECT_LE(st.solve.iterations, 16);
  EXPECT_GT(model.system().n_free(), 5000u); // large enough for two coarsened levels
}

// A refinement whose coarse mesh could not follow the geometry (cases/radial_well's sizes / 4
// refined 5 times: a well of 4 chords at the coarse level) distorts the triangles at the
// circle: the worst one's shape quality is reported with the key to change.
TEST(FlowMesh, ARefinementThatDistortsTheMeshWarns) {
  auto config = [](int levels) {
    return flow::parse_flow_config(
        "schema = 1\n[case]\nname = \"t\"\n[coupling]\nwindows = 1\n[flow.mesh]\nkind = "
        "\"perforation\"\nouter_radius = 0.03\nwell_radius = 0.01\n"
        "size_well = 0.000625\nsize_outer = 0.000875\nrefinements = " +
            std::to_string(levels) + "\n[flow.boundary.well]\npressure = 0.0\n",
        "case.toml", ".");
  };
  testing::internal::CaptureStderr();
  flow::build_mesh_hierarchy(config(5), {});
  const std::string warned = testing::internal::GetCapturedStderr();
  EXPECT_NE(warned.find("mesh refined 5 times"), std::string::npos) << warned;
  EXPECT_NE(warned.find("flow.mesh.refinements"), std::string::npos) << warned;
  testing::internal::CaptureStderr();
  flow::build_mesh_hierarchy(config(2), {}); // a coarse mesh that follows the circles
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
}

TEST(FlowMesh, CaseNamingAnAbsentBoundaryFailsInBuildMesh) {
  flow::FlowConfig c = flow::parse_flow_config(R"(
schema = 1
[case]
name = "t"
[coupling]
windows = 1
[flow.mesh]
kind = "rings"
n_rings = 3
n_sectors = 8
[flow.boundary.reservoir]
pressure = 1.0
)",
                                               "case.toml", ".");
  try {
    flow::build_mesh(c, {});
    FAIL() << "accepted a boundary the mesh lacks";
  } catch (const flow::MeshError& e) {
    EXPECT_NE(std::string(e.what()).find("'reservoir'"), std::string::npos) << e.what();
  }
}

} // namespace
