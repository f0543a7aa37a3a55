// The project's .msh reader (flow_solver/src/msh_reader.cpp): on gmsh's own files, in both
// versions it reads, it gives the mesh gmsh's API gives (the generator's mesh, node for node);
// on malformed files it refuses with a MeshError naming the file and the line, where gmsh 4.8
// crashed (kSliverMiscounted, found by tests/fuzz/fuzz_msh: a node count one short of the nodes
// listed, so a triangle names a node gmsh skipped).
#include "flow/flow_config.hpp"
#include "flow/mesh_builder.hpp"
#include "flow/mesh_hierarchy.hpp"

#include <gmsh.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

namespace {

namespace fs = std::filesystem;

fs::path folder() {
  const fs::path d = fs::temp_directory_path() / ("msh_reader_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

// `xy_tolerance`: gmsh writes coordinates with 16 significant digits, so its file holds the
// generated mesh to within half a unit in the 16th digit (5e-17 of the largest coordinate).
void expect_same(const coupler::CouplingMesh& a, const coupler::CouplingMesh& b,
                 double xy_tolerance = 0.0) {
  ASSERT_EQ(a.xy.size(), b.xy.size());
  double scale = 0.0, worst = 0.0;
  for (std::size_t i = 0; i < a.xy.size(); ++i) {
    scale = std::max(scale, std::abs(b.xy[i]));
    worst = std::max(worst, std::abs(a.xy[i] - b.xy[i]));
  }
  EXPECT_LE(worst, xy_tolerance * scale);
  EXPECT_EQ(a.triangles, b.triangles);
  EXPECT_EQ(a.boundary_edges, b.boundary_edges);
  EXPECT_EQ(a.edge_tags, b.edge_tags);
  EXPECT_EQ(a.tag_names, b.tag_names);
}

// gmsh rewrites the file it just wrote in another version (binary: 1).
void convert(const fs::path& from, const fs::path& to, double version, int binary = 0) {
  gmsh::open(from.string());
  gmsh::option::setNumber("Mesh.MshFileVersion", version);
  gmsh::option::setNumber("Mesh.Binary", binary);
  gmsh::write(to.string());
  gmsh::option::setNumber("Mesh.Binary", 0);
  gmsh::clear();
}

TEST(MshReader, GivesWhatGmshGivesOnGmshFilesInBothVersions) {
  const fs::path d = folder();
  for (const char* shape : {"circle", "square"}) {
    flow::PerforationSpec s = flow::schema_defaults().mesh.perforation;
    s.outer_shape = shape;
    s.size_well = 0.003;
    s.size_outer = 0.02;
    const fs::path v41 = d / (std::string(shape) + "_41.msh");
    const coupler::CouplingMesh generated = flow::generate_perforation_mesh(s, v41);
    ASSERT_GT(generated.n_triangles(), 100u);
    SCOPED_TRACE(shape);
    expect_same(flow::read_msh(v41), generated, 1e-16);
    const fs::path v22 = d / (std::string(shape) + "_22.msh");
    convert(v41, v22, 2.2);
    expect_same(flow::read_msh(v22), generated, 1e-16);
    const fs::path bin = d / (std::string(shape) + "_41_binary.msh");
    convert(v41, bin, 4.1, 1);
    expect_same(flow::read_msh(bin), generated, 1e-16); // from the ASCII file's digits
    // write_msh writes binary 4.1 from memory: read back bit for bit.
    const fs::path own = d / (std::string(shape) + "_write_msh.msh");
    flow::write_msh(generated, own);
    expect_same(flow::read_msh(own), generated);
  }
  fs::remove_all(d);
}

std::string refusal(const std::string& text) {
  try {
    flow::read_msh_text(text, "bad.msh");
  } catch (const flow::MeshError& e) {
    return e.what();
  }
  return "accepted";
}

const std::string kFormat22 = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n";
// tests/hard_cases/sliver.msh with its node count 5 turned into 4 (gmsh 4.8: SIGSEGV).
const std::string kSliverMiscounted =
    kFormat22 +
    "$PhysicalNames\n3\n1 1 \"left\"\n1 2 \"right\"\n2 3 \"bed\"\n$EndPhysicalNames\n"
    "$Nodes\n4\n1 0 0 0\n2 0.04 0 0\n3 0.04 0.02 0\n4 0 0.02 0\n5 0.02 1e-9 0\n$EndNodes\n"
    "$Elements\n6\n1 1 2 1 1 4 1\n2 1 2 2 2 2 3\n3 2 2 3 3 1 2 5\n4 2 2 3 3 1 5 4\n"
    "5 2 2 3 3 5 2 3\n6 2 2 3 3 5 3 4\n$EndElements\n";
const std::string kNodes = "$Nodes\n3\n1 0 0 0\n2 1 0 0\n3 0 1 0\n$EndNodes\n";

TEST(MshReader, RefusesMalformedFilesNamingTheLine) {
  const std::string tri = "$Elements\n1\n1 2 2 1 1 1 2 3\n$EndElements\n";
  EXPECT_EQ(refusal(kFormat22 + kNodes + tri), "accepted");
  const std::pair<std::string, std::string> cases[] = {
      {kSliverMiscounted, "bad.msh:16: expected $EndNodes, got '5 0.02 1e-9 0'"},
      {kFormat22 + "$Nodes\n7\n1 0 0 0\n2 1 0 0\n3 0 1 0\n$EndNodes\n" + tri,
       "bad.msh:9: expected a node tag, got '$EndNodes'"},
      {kFormat22 + kNodes + "$Elements\n1\n1 2 2 1 1 1 2 9\n$EndElements\n",
       "element refers to unknown node 9"},
      {"this is not a mesh\n", "bad.msh:1: expected a section"},
      {"$Nodes\n", "bad.msh:1: not a .msh file"},
      {"", "an empty file"},
      {"$MeshFormat\n2.2 1 8\n$EndMeshFormat\n", "bad.msh:2: a binary MSH 2 file"},
      {"$MeshFormat\n4.1 1 8\n\x01\x00", "the file ends inside the endianness word"},
      {"$MeshFormat\n4.1 1 8\n" + std::string("\x01\x00\x00\x00\n$EndMeshFormat\n$Nodes\n", 27) +
           std::string(8, '\xff') + "\n$EndNodes\n",
       "the number of node blocks = 18446744073709551615 is more than the rest of the file"},
      {"$MeshFormat\n3.0 0 8\n$EndMeshFormat\n", "bad.msh:2: MSH format version 3"},
      {kFormat22 + kNodes, "no $Elements section"},
      {kFormat22 + kNodes + kNodes + tri, "bad.msh:10: a second $Nodes section"},
      {kFormat22 + "$Nodes\n-1\n$EndNodes\n", "bad.msh:5: the number of nodes is negative"},
      {kFormat22 + "$Nodes\n99999999999\n$EndNodes\n",
       "bad.msh:5: the number of nodes = 99999999999 is more than the rest of the file can hold"},
      {kFormat22 + "$Nodes\n2\n1 0 0 0\n1 1 0 0\n$EndNodes\n",
       "bad.msh:7: node 1 is defined twice"},
      {kFormat22 + "$Nodes\n1\n1 0 zero 0\n$EndNodes\n", "bad.msh:6: expected y, got 'zero'"},
      {kFormat22 + kNodes + "$Elements\n1\n1 2 2 1 1 1 2 3 3\n$EndElements\n",
       "bad.msh:12: more node tags than a triangle has"},
      {kFormat22 + kNodes + "$Elements\n1\n1 3 2 1 1 1 2 3 3\n$EndElements\n",
       "only 3-node triangles are supported, found gmsh element type 3"},
      {kFormat22 + kNodes + "$Elements\n1\n1 77 2 1 1 1 2 3\n$EndElements\n",
       "bad.msh:12: unknown gmsh element type 77"},
      {kFormat22 + "$PhysicalNames\n1\n1 1 \"well\n$EndPhysicalNames\n",
       "bad.msh:6: expected a quoted physical name"},
      {kFormat22 + kNodes + "$Elements\n2\n1 2 2 1 1 1 2 3\n2 8 2 5 2 1 2 3\n$EndElements\n",
       "boundary 'tag5' holds non-linear line elements (gmsh type 8)"},
      {kFormat22 + kNodes + "$NodeData\n1\n", "the file ends where $EndNodeData was expected"},
  };
  for (const auto& [text, says] : cases) {
    const std::string got = refusal(text);
    EXPECT_NE(got.find(says), std::string::npos)
        << "expected: " << says << "\ngot: " << got << "\nfor:\n"
        << text;
  }
}

TEST(MshReader, ReadsBoundariesOfBothVersionsByPhysicalTagThenEntity) {
  // Two named curves (physical 2 "top" listed before physical 1 "bottom" in the file) over
  // three curve entities: groups come out by physical tag, each one's edges by entity tag.
  const std::string v22 =
      kFormat22 + "$PhysicalNames\n2\n1 2 \"top\"\n1 1 \"bottom\"\n$EndPhysicalNames\n" + kNodes +
      "$Elements\n4\n1 1 2 2 9 3 1\n2 1 2 1 7 1 2\n3 1 2 1 4 2 1\n"
      "4 2 2 3 1 1 2 3\n$EndElements\n";
  const coupler::CouplingMesh m = flow::read_msh_text(v22, "v22.msh");
  EXPECT_EQ(m.tag_names, (std::vector<std::string>{"bottom", "top"}));
  EXPECT_EQ(m.edge_tags, (std::vector<std::int32_t>{0, 0, 1}));
  EXPECT_EQ(m.boundary_edges, (std::vector<std::int32_t>{1, 0, 0, 1, 2, 0})); // entity 4, 7, 9
  // The same mesh in MSH 4.1: curves' physical tags in $Entities, elements in blocks.
  const std::string v41 =
      "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n"
      "$PhysicalNames\n2\n1 2 \"top\"\n1 1 \"bottom\"\n$EndPhysicalNames\n"
      "$Entities\n0 3 1 0\n4 0 0 0 1 0 0 1 1 0\n7 0 0 0 1 0 0 1 1 0\n9 0 0 0 1 1 0 1 2 0\n"
      "1 0 0 0 1 1 0 0 0\n$EndEntities\n"
      "$Nodes\n1 3 1 3\n2 1 0 3\n1\n2\n3\n0 0 0\n1 0 0\n0 1 0\n$EndNodes\n"
      "$Elements\n4 4 1 4\n1 9 1 1\n1 3 1\n1 7 1 1\n2 1 2\n1 4 1 1\n3 2 1\n2 1 2 1\n4 1 2 3\n"
      "$EndElements\n";
  const coupler::CouplingMesh n = flow::read_msh_text(v41, "v41.msh");
  expect_same(n, m);
}

} // namespace
