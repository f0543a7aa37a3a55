// column_fluid: a whole fluid participant, to show what a new fluid model takes. Darcy flow
// along the rectangle [0, L] x [0, H] of the case's [flow.mesh] (width, height, nx, ny), from
// the `left` boundary's pressure to the `right` one's, no flow through top and bottom, with the
// Kozeny-Carman permeability of the bed's mean porosity:
//   p(x) = p_left + (p_right - p_left) x / L,   Q = t H k(phi) (p_left - p_right) / (mu L).
// The coupling dialog is coupler::Participant's; this file keeps only the physics. In a case:
//   [participants.fluid]
//   program = "column_fluid"    # cosim adds --cosim, --name, --case, --out
#include "coupler/case_file.hpp"
#include "coupler/participant.hpp"

#include <cstdio>
#include <string>

int main(int argc, char** argv) {
  coupler::ParticipantArgs args;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i], value = argv[i + 1];
    if (flag == "--cosim") {
      args.endpoint = value;
    } else if (flag == "--name") {
      args.name = value;
    } else if (flag == "--case") {
      args.case_file = value;
    } else if (flag == "--out") {
      args.out_dir = value;
    } else if (flag == "--keys") {
      args.keys = value;
    }
  }
  try {
    const coupler::Case c = coupler::Case::load(args.case_file);
    const double L = c.get_f64("flow.mesh.width"), H = c.get_f64("flow.mesh.height"); // m
    const auto nx = c.get_i64("flow.mesh.nx"), ny = c.get_i64("flow.mesh.ny");
    const double p_left = c.get_f64("flow.boundary.left.pressure");   // Pa
    const double p_right = c.get_f64("flow.boundary.right.pressure"); // Pa
    const double mu = c.get_f64("flow.viscosity"), t = c.get_f64("flow.thickness");
    const double C = c.get_f64("flow.permeability.coefficient"); // m^2

    // The mesh: nx x ny cells, two counter-clockwise triangles each; tags as flow_solver's.
    coupler::CouplingMesh mesh;
    mesh.tag_names = {"left", "right", "bottom", "top"};
    auto node = [&](std::int64_t i, std::int64_t j) { return static_cast<int>(j * (nx + 1) + i); };
    for (std::int64_t j = 0; j <= ny; ++j) {
      for (std::int64_t i = 0; i <= nx; ++i) {
        mesh.xy.insert(mesh.xy.end(), {L * i / nx, H * j / ny});
      }
    }
    for (std::int64_t j = 0; j < ny; ++j) {
      for (std::int64_t i = 0; i < nx; ++i) {
        mesh.triangles.insert(mesh.triangles.end(),
                              {node(i, j), node(i + 1, j), node(i + 1, j + 1), node(i, j),
                               node(i + 1, j + 1), node(i, j + 1)});
      }
    }
    auto edge = [&](int a, int b, int tag) {
      mesh.boundary_edges.insert(mesh.boundary_edges.end(), {a, b});
      mesh.edge_tags.push_back(tag);
    };
    for (std::int64_t j = 0; j < ny; ++j) {
      edge(node(0, j + 1), node(0, j), 0);   // left, walked with the domain on the left
      edge(node(nx, j), node(nx, j + 1), 1); // right
    }
    for (std::int64_t i = 0; i < nx; ++i) {
      edge(node(i, 0), node(i + 1, 0), 2);   // bottom
      edge(node(i + 1, ny), node(i, ny), 3); // top
    }
    const std::vector<double> areas = mesh.triangle_areas();

    coupler::Participant coupling(args, "fluid", {{"steady", "1"}, {"flux", "1"}});
    coupling.publish_mesh(mesh);
    while (auto w = coupling.receive_porosity(mesh.n_triangles())) {
      double area = 0.0, pore = 0.0;
      for (std::size_t e = 0; e < areas.size(); ++e) {
        area += areas[e];
        pore += w->data.porosity[e] * areas[e];
      }
      const double phi = pore / area, e = phi / (1.0 - phi);
      const double k = C * e * e * e / (1.0 + e);                 // m^2
      const double q = t * H * k * (p_left - p_right) / (mu * L); // m^3/s
      coupler::PressureData out;
      for (std::size_t n = 0; n < mesh.n_nodes(); ++n) {
        out.pressure.push_back(p_left + (p_right - p_left) * mesh.xy[2 * n] / L);
      }
      out.flux = {-q, q, 0.0, 0.0}; // positive out of the domain: in on the left, out right
      out.stats = {{"iterations", 0.0}, {"residual", 0.0}, {"permeability", k}};
      coupling.send_pressure(out);
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "column_fluid: %s\n", e.what());
    return 1;
  }
}
