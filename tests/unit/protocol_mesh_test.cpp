// CouplingMesh and the typed POROSITY / PRESSURE payloads: areas, hash, validation, and the
// checks a receiver runs against the mesh sizes.
#include "coupler/codec.hpp"
#include "coupler/coupling_mesh.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace {

using namespace coupler;

// Unit square cut along its diagonal: two CCW triangles of area 1/2.
CouplingMesh square() {
  CouplingMesh m;
  m.xy = {0, 0, 1, 0, 1, 1, 0, 1};
  m.triangles = {0, 1, 2, 0, 2, 3};
  m.boundary_edges = {0, 1, 1, 2, 2, 3, 3, 0};
  m.edge_tags = {1, 0, 1, 0};
  m.tag_names = {"outer", "well"};
  return m;
}

std::string failure(const std::function<void()>& f) {
  try {
    f();
  } catch (const ProtocolError& e) {
    return e.code() + ": " + e.what();
  }
  return "accepted";
}

TEST(CouplingMesh, AreasAreExactForASquare) {
  auto a = square().triangle_areas();
  ASSERT_EQ(a.size(), 2u);
  EXPECT_EQ(a[0], 0.5); // exact in binary: 0.5 * (1*1 - 0*1)
  EXPECT_EQ(a[1], 0.5);
}

TEST(CouplingMesh, HashSeesEveryPart) {
  const auto h = square().hash();
  EXPECT_EQ(h, square().hash());
  auto moved = square();
  moved.xy[4] = std::nextafter(1.0, 2.0); // one ulp
  auto renumbered = square();
  renumbered.triangles = {1, 2, 0, 0, 2, 3};
  auto retagged = square();
  retagged.edge_tags[0] = 0;
  auto renamed = square();
  renamed.tag_names = {"outer", "wel"};
  auto edges = square();
  edges.boundary_edges[0] = 1;
  edges.boundary_edges[1] = 0;
  for (const auto* m : {&moved, &renumbered, &retagged, &renamed, &edges}) {
    EXPECT_NE(m->hash(), h);
  }
  EXPECT_EQ(mesh_hash_hex(square()).size(), 16u);
}

TEST(CouplingMesh, ValidateNamesTheFirstBadEntry) {
  auto bad = [](auto&& edit) {
    auto m = square();
    edit(m);
    return failure([&] { m.validate(); });
  };
  EXPECT_EQ(bad([](CouplingMesh&) {}), "accepted");
  EXPECT_EQ(bad([](CouplingMesh& m) { m.triangles[4] = 9; }),
            "bad_mesh: mesh: triangle 1 refers to node 9 (there are 4)");
  EXPECT_EQ(bad([](CouplingMesh& m) { std::swap(m.triangles[4], m.triangles[5]); }),
            "bad_mesh: mesh: triangle 1 has area -0.5 (clockwise or degenerate)");
  EXPECT_EQ(bad([](CouplingMesh& m) { m.xy[3] = NAN; }),
            "bad_mesh: mesh: node 1 has a non-finite coordinate");
  EXPECT_EQ(bad([](CouplingMesh& m) { m.edge_tags[2] = 2; }),
            "bad_mesh: mesh: boundary edge 2 has tag 2 (there are 2 tags)");
  EXPECT_EQ(bad([](CouplingMesh& m) { m.boundary_edges[7] = -1; }),
            "bad_mesh: mesh: boundary edge 3 refers to node -1 (there are 4)");
  EXPECT_EQ(bad([](CouplingMesh& m) { m.tag_names[1] = "a,b"; }),
            "bad_mesh: mesh: tag name 'a,b' is not [A-Za-z0-9_.-]+");
  EXPECT_EQ(bad([](CouplingMesh& m) { m.edge_tags.pop_back(); }),
            "bad_mesh: mesh: edge_tags has 3 values for 4 boundary edges");
  EXPECT_EQ(bad([](CouplingMesh& m) { m.triangles = {0, 1, 2, 0, 0, 0}; }),
            "bad_mesh: mesh: triangle 1 has area 0 (clockwise or degenerate)");
}

TEST(CouplingMesh, FoldsAndSliversAreRefused) {
  // A third triangle laid over the first (same nodes): edge 0-1 used twice on the same side.
  CouplingMesh m = square();
  m.triangles.insert(m.triangles.end(), {0, 1, 2});
  EXPECT_NE(failure([&] { m.validate(); }).find("folded"), std::string::npos);
  // The same overlap with its own copies of the nodes (a tangled mesh: no shared edge; the
  // areas add up to 1.5x the square): a centroid lies inside another triangle.
  m = square();
  m.xy.insert(m.xy.end(), {0, 0, 1, 0, 1, 1});
  m.triangles.insert(m.triangles.end(), {4, 5, 6});
  const std::string tangled = failure([&] { m.validate(); });
  EXPECT_NE(tangled.find("folded"), std::string::npos) << tangled;
  EXPECT_NE(tangled.find("inside triangle"), std::string::npos) << tangled;
  // A sliver: a triangle whose apex sits 1e-8 off its base of 1 (area / edge^2 = 5e-9).
  m = square();
  m.xy.insert(m.xy.end(), {0.5, -1e-8});
  m.triangles.insert(m.triangles.end(), {0, 4, 1});
  const std::string sliver = failure([&] { m.validate(); });
  EXPECT_NE(sliver.find("sliver"), std::string::npos) << sliver;
  EXPECT_NE(sliver.find("triangle 2"), std::string::npos) << sliver;
  // A fine but valid refinement passes: the square cut into 2 x 200 x 200 triangles.
  CouplingMesh fine;
  const int n = 200;
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      fine.xy.insert(fine.xy.end(), {1.0 * i / n, 1.0 * j / n});
    }
  }
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i, b = a + 1, c = a + n + 2, d = a + n + 1;
      fine.triangles.insert(fine.triangles.end(), {a, b, c, a, c, d});
    }
  }
  EXPECT_EQ(failure([&] { fine.validate(); }), "accepted");
}

TEST(CouplingMesh, MeshMessageRoundTrips) {
  auto m = square();
  auto back = read_mesh_message(decode(encode(make_mesh_message(m, "fluid"))));
  EXPECT_EQ(back.xy, m.xy);
  EXPECT_EQ(back.triangles, m.triangles);
  EXPECT_EQ(back.boundary_edges, m.boundary_edges);
  EXPECT_EQ(back.edge_tags, m.edge_tags);
  EXPECT_EQ(back.tag_names, m.tag_names);
  auto msg = make_mesh_message(m, "fluid");
  msg.set("hash", std::string("0000000000000000"));
  EXPECT_EQ(failure([&] { read_mesh_message(msg); }).substr(0, 8), "bad_mesh");
  EXPECT_EQ(
      failure([&] { read_mesh_message(Message(MessageType::Porosity, "dem")); }).substr(0, 10),
      "unexpected");
}

TEST(Porosity, ReaderChecksAgainstTheMesh) {
  PorosityData d{{0.25, 0.75}, {{"solid_area", 0.5}, {"n_particles", 10}}};
  auto msg = make_porosity_message(d, 4, 0.004, "dem");
  auto back = read_porosity_message(decode(encode(msg)), 2);
  EXPECT_EQ(back.porosity, d.porosity);
  EXPECT_EQ(back.totals, d.totals);
  EXPECT_EQ(failure([&] { read_porosity_message(msg, 3); }),
            "length_mismatch: POROSITY from 'dem' (window 4): array 'porosity' has 2 values, the "
            "mesh has 3 triangles");
  for (auto [value, want] :
       {std::pair{double(NAN), "non_finite: POROSITY from 'dem' (window 4): "
                               "porosity of triangle 1 is nan"},
        std::pair{-double(INFINITY), "non_finite: POROSITY from 'dem' (window 4): "
                                     "porosity of triangle 1 is -inf"},
        std::pair{1.0000000000000002, "out_of_range: POROSITY from 'dem' "
                                      "(window 4): porosity of triangle 1 "
                                      "is 1.0000000000000002, outside [0, 1]"},
        std::pair{-0.0, "accepted"}, std::pair{1.0, "accepted"}}) {
    PorosityData bad{{0.5, value}, {}};
    EXPECT_EQ(
        failure([&] { read_porosity_message(make_porosity_message(bad, 4, 0.004, "dem"), 2); }),
        want);
  }
}

TEST(Pressure, ReaderChecksAgainstTheMesh) {
  PressureData d{{1e6, 0, 0, 1e6}, {-1e-6, 1e-6}, {{"iterations", 3}, {"residual", 1e-12}}};
  auto msg = make_pressure_message(d, 0, 0.0, "fluid");
  auto back = read_pressure_message(decode(encode(msg)), 4, 2);
  EXPECT_EQ(back.pressure, d.pressure);
  EXPECT_EQ(back.flux, d.flux);
  EXPECT_EQ(back.stats, d.stats);
  EXPECT_EQ(failure([&] { read_pressure_message(msg, 5, 2); }).substr(0, 15), "length_mismatch");
  EXPECT_EQ(failure([&] { read_pressure_message(msg, 4, 3); }).substr(0, 15), "length_mismatch");
  d.flux[1] = NAN;
  EXPECT_EQ(failure([&] { read_pressure_message(make_pressure_message(d, 0, 0.0, "f"), 4, 2); }),
            "non_finite: PRESSURE from 'f' (window 0): flux of tag 1 is nan");
  d.flux[1] = 0;
  d.stats["residual"] = INFINITY;
  EXPECT_EQ(failure([&] {
              read_pressure_message(make_pressure_message(d, 0, 0.0, "f"), 4, 2);
            }).substr(0, 10),
            "non_finite");
}

} // namespace
