// flow_fenicsx_mesh: builds the fluid mesh of a case with the C++ flow_solver's own code
// (flow::build_mesh) and writes it as raw arrays for darcy_fenicsx.py, so the FEniCSx model
// runs on the very mesh, node order and coordinate bits the C++ solver publishes (the MESH
// hashes agree) without re-implementing the mesher.
//
// Sample run:
//   flow_fenicsx_mesh --case cases/radial_well/case.toml --work out/x/fenicsx_mesh
//       --output out/x/fenicsx_mesh/mesh.bin [--porosity]
//
// Output (little-endian): "SCMESH1\n", int64 n_nodes, n_triangles, n_edges, n_tag_bytes,
// n_porosity; f64 xy[2 n_nodes]; i32 triangles[3 n_triangles]; i32 boundary_edges[2 n_edges];
// i32 edge_tags[n_edges]; the tag names joined by ',' (n_tag_bytes); f64 porosity[n_porosity]
// (the case's standalone [flow.porosity], with --porosity; else n_porosity = 0).

#include "flow/flow_config.hpp"

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

namespace {

template <class T> void write_array(std::ofstream& out, const std::vector<T>& v) {
  out.write(reinterpret_cast<const char*>(v.data()),
            static_cast<std::streamsize>(v.size() * sizeof(T)));
}

int usage() {
  std::cerr << "usage: flow_fenicsx_mesh --case CASE.toml --work DIR --output FILE "
               "[--porosity]\n";
  return 2;
}

} // namespace

int main(int argc, char** argv) {
  std::string case_file, work, output;
  bool with_porosity = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--porosity") {
      with_porosity = true;
    } else if (i + 1 < argc && a == "--case") {
      case_file = argv[++i];
    } else if (i + 1 < argc && a == "--work") {
      work = argv[++i];
    } else if (i + 1 < argc && a == "--output") {
      output = argv[++i];
    } else {
      return usage();
    }
  }
  if (case_file.empty() || work.empty() || output.empty()) {
    return usage();
  }
  try {
    const flow::FlowConfig config = flow::read_flow_config(case_file);
    std::filesystem::create_directories(work);
    const coupler::CouplingMesh mesh = flow::build_mesh(config, work);
    std::vector<double> porosity;
    if (with_porosity) {
      porosity = flow::initial_porosity(config, mesh);
    }
    std::string tags;
    for (const auto& t : mesh.tag_names) {
      tags += (tags.empty() ? "" : ",") + t;
    }
    const std::string tmp = output + ".part";
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      if (!out) {
        std::cerr << "flow_fenicsx_mesh: cannot write " << tmp << "\n";
        return 1;
      }
      out.write("SCMESH1\n", 8);
      const std::vector<std::int64_t> counts = {
          static_cast<std::int64_t>(mesh.n_nodes()), static_cast<std::int64_t>(mesh.n_triangles()),
          static_cast<std::int64_t>(mesh.edge_tags.size()), static_cast<std::int64_t>(tags.size()),
          static_cast<std::int64_t>(porosity.size())};
      write_array(out, counts);
      write_array(out, mesh.xy);
      write_array(out, mesh.triangles);
      write_array(out, mesh.boundary_edges);
      write_array(out, mesh.edge_tags);
      out.write(tags.data(), static_cast<std::streamsize>(tags.size()));
      write_array(out, porosity);
      if (!out) {
        std::cerr << "flow_fenicsx_mesh: cannot write " << tmp << "\n";
        return 1;
      }
    }
    // Readers never see a half-written file.
    std::filesystem::rename(tmp, output);
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 2;
  }
  return 0;
}
