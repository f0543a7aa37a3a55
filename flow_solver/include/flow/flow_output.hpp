#pragma once
/// flow.h5 + flow.xdmf: the mesh and the fields of one solve, for ParaView and for tests.
///   /mesh/xy (n_nodes x 2, m)   /mesh/triangles (n_triangles x 3)
///   /mesh/boundary_edges (n_edges x 2)   /mesh/edge_tags (n_edges), attribute tag_names
///   /porosity, /permeability (m^2) per triangle; /pressure (Pa) per node;
///   /velocity (n_triangles x 2, m/s) Darcy velocity; /flux (n_tags, m^3/s, out > 0),
///   attribute tag_names; /stats attributes (iterations, residual, seconds, ...).

#include "coupler/coupling_mesh.hpp"

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace flow {

struct FlowFields {
  std::vector<double> porosity, permeability, pressure, velocity, flux;
  std::map<std::string, double> stats;
  /// In a coupled run: the window of the porosity these fields answer, and the reason of
  /// cosim's BYE ("done": the run ended cleanly). Root attributes `window` and `end`.
  std::int64_t window = -1;
  std::string end;
};

/// Writes DIR/flow.h5 and DIR/flow.xdmf (creating DIR), with `window` and `end` as root
/// attributes when `end` is set. Each is written under a temporary
/// name and renamed into place, so a process killed while writing leaves no half file. Throws
/// std::runtime_error naming the file on an HDF5 failure.
void write_flow_output(const std::filesystem::path& dir, const coupler::CouplingMesh& mesh,
                       const FlowFields& fields);
/// Removes DIR/flow.h5 and DIR/flow.xdmf of an earlier run: a participant calls it at its
/// start, so a run that does not end cleanly leaves none rather than another run's fields.
void clear_flow_output(const std::filesystem::path& dir);

} // namespace flow
