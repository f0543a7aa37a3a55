#pragma once
/// Meshes for the Darcy solver: the perforation geometry generated with gmsh, a mesh read from a
/// .msh file, and two structured meshers (log-graded rings, rectangles) used by the verification
/// tests and the layered case. Every mesh comes out as a coupler::CouplingMesh: xy, CCW
/// triangles, tagged boundary edges and tag names.

#include "coupler/coupling_mesh.hpp"

#include <cstddef>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

namespace flow {

/// A mesh that cannot be used: the message names the file (if any), the entity and the value.
class MeshError : public std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The perforation cross-section: an outer boundary ("outer", holds the reservoir pressure)
/// around a circular well ("well") of radius well_radius centred at the origin.
struct PerforationSpec {
  // [flow.mesh]: the defaults are the schema's (flow::schema_defaults().mesh.perforation).
  std::string outer_shape; ///< "circle" (radius outer_radius) or "square"
  double outer_radius{};   ///< m, r_e (circle)
  double half_width{};     ///< m, half the side of the square
  double well_radius{};    ///< m, r_w
  double size_well{};      ///< m, element size at the well
  double size_outer{};     ///< m, element size far from the well
  /// Element size grows linearly with the distance from the centre, h = size_well r / r_w,
  /// capped at size_outer: the grading a log-radial solution asks for.
  int algorithm{}; ///< gmsh Mesh.Algorithm (5 Delaunay is faster for huge meshes)
};

/// Generates the mesh with the gmsh API and, if `msh_out` is not empty, writes it there
/// (MSH 4.1, with physical groups "outer", "well" and "domain", readable by dolfinx' gmshio).
coupler::CouplingMesh generate_perforation_mesh(const PerforationSpec& spec,
                                                const std::filesystem::path& msh_out = {});

/// Reads triangles and the named physical curves of an ASCII .msh file, MSH 2.2 or 4.1 (what
/// gmsh writes), with the project's own reader (msh_reader.cpp): a malformed file is a
/// MeshError naming the file and the line, never a crash. Physical curves without a name are
/// called "tag<N>". The order is the one gmsh's API gives.
coupler::CouplingMesh read_msh(const std::filesystem::path& file);
/// The same from the text of a file; `source` names it in messages.
coupler::CouplingMesh read_msh_text(std::string text, const std::string& source);

/// A structured annulus r_w <= r <= r_e: n_rings layers of nodes spaced geometrically in r
/// (each layer a scaled copy of the one inside it) and n_sectors nodes per ring; tags "well"
/// (r = r_w) and "outer" (r = r_e). On it P1 reproduces the Thiem solution at the nodes.
coupler::CouplingMesh make_ring_mesh(double well_radius, double outer_radius, int n_rings,
                                     int n_sectors);

/// [0, width] x [0, height] in nx x ny squares, each cut along the same diagonal; tags "left",
/// "right", "bottom", "top".
coupler::CouplingMesh make_rectangle_mesh(double width, double height, int nx, int ny);

/// Limits and requirements checked by check_mesh().
struct MeshRequirements {
  std::vector<std::string> required_tags;  ///< boundaries the case names (must exist)
  std::vector<std::string> dirichlet_tags; ///< at least one must be given and present
  std::size_t max_nodes = 0;               ///< 0 = no limit
  std::string source;                      ///< file or generator name, for messages
  bool allow_untagged = false;             ///< boundary edges without a tag are no-flow
};

/// Throws MeshError for: out-of-range node indices, non-finite coordinates, inverted or
/// degenerate triangles (area <= 1e-12 of the mean), boundary edges with a bad tag, a named
/// boundary the mesh lacks, no Dirichlet boundary, more nodes than max_nodes, and (unless
/// allow_untagged) an edge of the mesh's boundary that no tag covers.
void check_mesh(const coupler::CouplingMesh& mesh, const MeshRequirements& req);

/// Signed areas (m^2, positive for counter-clockwise triangles).
std::vector<double> signed_areas(const coupler::CouplingMesh& mesh);

/// Index of a tag name, or -1.
int find_tag(const coupler::CouplingMesh& mesh, const std::string& name);

} // namespace flow
