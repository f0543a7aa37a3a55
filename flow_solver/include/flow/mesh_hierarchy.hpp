#pragma once
/// The geometric multigrid's levels. Nested meshes: a coarse mesh (gmsh, sizes x 2^L) refined L
/// times uniformly, each triangle into four at its edge midpoints. Every fine node is either a copy
/// of a coarse node or the midpoint of a coarse edge; `parents` records which, so the
/// prolongation is the P1 interpolation without any geometric search. Midpoints of boundary
/// edges that lie on a circle are moved onto that circle (the refined well stays round), and
/// boundary edges keep the tag of the edge they split. A mesh without them (a user's .msh) gets
/// levels coarsened from its own nodes (make_coarsened_prolongations).

#include "coupler/coupling_mesh.hpp"
#include "flow/darcy_system.hpp"
#include "flow/linear_solver.hpp"

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace flow {

/// A boundary tag whose curve is a circle: refinement projects its edge midpoints onto it.
struct BoundaryCircle {
  std::string tag;
  double cx = 0.0, cy = 0.0; ///< m, centre
  double radius = 0.0;       ///< m
};

struct MeshHierarchy {
  /// levels[0] is the coarsest, levels.back() the mesh that is solved.
  std::vector<coupler::CouplingMesh> levels;
  /// parents[l] (l >= 1): two node indices of levels[l-1] per node of levels[l]; equal for a
  /// copy of a coarse node, the two ends of the coarse edge for a midpoint. parents[0] is empty.
  std::vector<std::vector<std::int32_t>> parents;

  const coupler::CouplingMesh& finest() const { return levels.back(); }
  int n_refinements() const { return static_cast<int>(levels.size()) - 1; }
};

/// One uniform refinement; `parents` receives two coarse nodes per fine node. The fine nodes
/// are numbered in the order a .msh reader meets them in the triangles (and boundary edges are
/// grouped by tag), so write_msh() + read_msh() give this mesh back node for node.
coupler::CouplingMesh refine_uniformly(const coupler::CouplingMesh& coarse,
                                       const std::vector<BoundaryCircle>& circles,
                                       std::vector<std::int32_t>& parents);

/// The hierarchy of `coarse` refined `refinements` times.
MeshHierarchy make_hierarchy(coupler::CouplingMesh coarse, int refinements,
                             const std::vector<BoundaryCircle>& circles);

/// The prolongations between the levels in free-dof numbering, coarsest first; the finest
/// level's dofs are `system`'s (built on hierarchy.finest()). A coarse node is constrained when
/// its copy on the finer level is; coarse dofs follow the order of their copies' dofs, so every
/// level inherits the Morton order of the finest.
std::vector<Prolongation> make_prolongations(const MeshHierarchy& hierarchy,
                                             const DarcySystem& system);

/// Coarse levels for cg_gmg on a mesh without nested ones (a user's .msh, or refinements = 0):
/// each level is a maximal independent set of the finer level's nodes (boundary nodes first,
/// in Morton order), and every other node is interpolated linearly from the smallest triangle
/// of coarse nodes within two edges that contains it (else along the nearest segment, else
/// from the nearest coarse node). Down to `max_coarse` free dofs; coarsest first, the finest
/// level's dofs `system`'s. Depends on the mesh only, so it is built once.
std::vector<Prolongation> make_coarsened_prolongations(const coupler::CouplingMesh& mesh,
                                                       const DarcySystem& system,
                                                       std::size_t max_coarse = 600);

/// Writes the mesh as binary MSH 4.1 (exact coordinates) with one physical curve per tag
/// (physical tag = index + 1, named) and the physical surface "domain".
void write_msh(const coupler::CouplingMesh& mesh, const std::filesystem::path& file);

} // namespace flow
