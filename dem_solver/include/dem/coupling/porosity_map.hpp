#pragma once
/// The DEM's side of the two-way coupling (DESIGN.md §2-3): particles onto the coupling mesh
/// (porosity per triangle, by a method the case chooses) and the fluid force on each particle
/// from the nodal pressure. See docs/COUPLING.md for the physical meaning of each choice.

#include "coupler/coupling_mesh.hpp"
#include "dem/coupling/mesh_locator.hpp"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace coupler {
class Case;
}

namespace dem {
struct Particles;
}

namespace dem::coupling {

/// How a particle's solid is spread over the triangles.
enum class PorosityMethod {
  Centroid,       ///< the whole particle area to the triangle holding its centre
  BoundingCircle, ///< the exact area of the bounding circle inside each triangle (the paper)
  Exact           ///< exact disc-triangle areas for discs, convex clipping for polygons
};
/// Which fluid force a particle gets.
enum class ForceModel {
  Overlap,  ///< F_p = -t sum_e |P_p ∩ T_e| share_e grad p_e (the porosity's own overlaps)
  Centroid, ///< F_p = -t A_p grad p of the triangle holding the centroid (a disc's centre)
  Seepage   ///< the overlap force times seepage_factor(phi_e): drag plus buoyancy of Darcy flow
};

/// The seepage force's factor on the overlap force -t |P ∩ T_e| grad p_e. In a porous matrix
/// (phi <= limit) the grains of a triangle take its whole pressure drop, 1 / (1 - phi); above
/// the limit they no longer form a matrix and the factor falls linearly in the solid fraction
/// to 1 at phi = 1, where a lone grain feels the pressure gradient on its own volume. Bounded
/// by 1 / (1 - limit), continuous at the limit.
inline double seepage_factor(double phi, double limit) {
  if (phi <= limit) {
    return 1.0 / (1.0 - phi);
  }
  const double top = 1.0 / (1.0 - limit);
  return 1.0 + (top - 1.0) * (1.0 - phi) / (1.0 - limit);
}

/// The [dem.coupling] table.
struct CouplingSettings {
  PorosityMethod porosity_map = PorosityMethod::Exact;
  ForceModel fluid_force = ForceModel::Overlap;
  double porosity_floor = 0.0; ///< smallest porosity sent; overfilled triangles are clamped
  /// Porosity above which the seepage factor falls back to 1 (seepage_factor).
  double seepage_porosity_limit = 0.7;
  /// Test hook: drop the solid of the fullest triangle from the porosity (not from the
  /// totals' particle area), so the solid_volume check must fail.
  bool test_drop_solid = false;
  std::int64_t test_drop_solid_window = 0; ///< the hook acts from this window on
  /// OpenMP threads for the map and the fluid force (dem_solver sets dem.threads); the result
  /// is bitwise the same for any count.
  int threads = 1;
};
/// Reads dem.coupling.* (defaults from the schema). Throws CaseError naming file, key, value.
CouplingSettings read_coupling_settings(const coupler::Case& c);
PorosityMethod parse_porosity_method(const std::string& s); ///< throws std::invalid_argument
ForceModel parse_force_model(const std::string& s);         ///< throws std::invalid_argument
const char* to_string(PorosityMethod m);
const char* to_string(ForceModel m);

/// The particles as the maps see them: centre, bounding radius and, for a polygon, its convex
/// vertices in world coordinates (x0 y0 x1 y1 ...; an empty list is a disc of that radius).
struct Shapes {
  std::vector<double> x, y;                ///< m
  std::vector<double> radius;              ///< m, bounding radius
  std::vector<std::vector<double>> vertex; ///< m, per particle; empty (or absent) = disc
  /// Optional, per particle: a triangle at or near its centre (the last map's centre triangle),
  /// -1 unknown; the centre is then found by walking from it instead of a bucket search.
  std::vector<std::int32_t> hint;
  std::size_t size() const { return x.size(); }
  bool is_polygon(std::size_t i) const { return i < vertex.size() && vertex[i].size() >= 6; }
  double area(std::size_t i) const; ///< m^2, the true particle area
};
/// The discs and polygons of the DEM, polygons with their world vertices at the current pose.
Shapes shapes_of(const Particles& p);

/// One exchange's map.
struct PorosityMap {
  std::vector<double> porosity; ///< per triangle, clamped to [floor, 1]
  std::vector<double> solid;    ///< m^2, S_e before clamping
  std::vector<double> share;    ///< kept/S_e per triangle (1 when nothing was clamped)
  /// CSR per particle: its pieces part_tri[k], part_area[k] (m^2, before clamping) for k in
  /// [part_start[i], part_start[i+1]).
  std::vector<std::uint32_t> part_start;
  std::vector<std::int32_t> part_tri;
  std::vector<double> part_area;
  std::vector<std::int32_t> centre_tri; ///< triangle holding each centre, -1 outside
  double particle_area_in_mesh = 0.0;   ///< m^2, exact, whatever the method (the checks' truth)
  double mapped_area = 0.0;             ///< m^2, sum_e (1 - phi_e) A_e as sent
  double clamped_area = 0.0;            ///< m^2, solid lost to the floor in overfilled triangles
  std::int64_t n_clamped = 0;           ///< triangles clamped
  std::int64_t n_outside = 0;           ///< particles with no solid mapped onto the mesh
  /// m^2, sum_e min(S_e exact, (1 - floor) A_e): what an exact map would send.
  double exact_kept_area = 0.0;
  /// m^2, what cosim's solid_volume check compares with sum_e (1 - phi_e) A_e: the exact
  /// particle area in the mesh, clamped per triangle as the porosity is (contact overlaps
  /// pass), so only a map's own error (and the test hook) shows.
  double totals_solid_area() const { return exact_kept_area; }
};

/// The exact area of particle i inside the mesh (discs: disc-triangle; polygons: clipping), m^2.
double exact_area_in_mesh(const Shapes& s, std::size_t i, const MeshLocator& loc,
                          std::vector<std::int32_t>& scratch);

/// Maps the particles onto loc.mesh(); `areas` are the triangle areas (m^2).
PorosityMap map_porosity(const Shapes& s, const MeshLocator& loc, const std::vector<double>& areas,
                         const CouplingSettings& cfg);

/// Per-triangle pressure gradient of the linear interpolant of the nodal pressure, Pa/m.
std::vector<std::array<double, 2>> pressure_gradients(const coupler::CouplingMesh& mesh,
                                                      const std::vector<double>& pressure);

/// The fluid force on each particle (N, into fx/fy, resized) and its sum; particles that get
/// none because they lie outside the mesh are counted in *n_outside. `seepage_limit`: the
/// porosity limit of seepage_factor (used by ForceModel::Seepage). `threads` OpenMP threads;
/// bitwise the same for any count.
std::array<double, 2> fluid_forces(const Shapes& s, const PorosityMap& map,
                                   const std::vector<std::array<double, 2>>& grad, double thickness,
                                   ForceModel model, double seepage_limit, std::vector<double>& fx,
                                   std::vector<double>& fy, std::int64_t* n_outside = nullptr,
                                   int threads = 1);

} // namespace dem::coupling
