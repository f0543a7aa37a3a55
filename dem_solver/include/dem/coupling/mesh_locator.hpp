#pragma once
/// Finding the coupling-mesh triangles under a point or a disc: a uniform bucket grid over the
/// mesh's bounding box, each bucket holding the triangles whose bounding box overlaps it.

#include "coupler/coupling_mesh.hpp"

#include <cstdint>
#include <vector>

namespace dem::coupling {

class MeshLocator {
public:
  /// Keeps a reference to `mesh` (which must outlive the locator). About one triangle per
  /// bucket on average, so a query tests O(1) triangles on a quasi-uniform mesh.
  explicit MeshLocator(const coupler::CouplingMesh& mesh);

  /// The triangle holding (x, y) (m), or -1 outside the mesh. A point on a shared edge goes to
  /// the first triangle of its bucket that holds it.
  std::int32_t locate(double x, double y) const;
  /// The same, walking from triangle `hint` across the edge the point lies beyond (a few steps
  /// for a point near the hint); falls back to locate() when the walk leaves the mesh or
  /// wanders, and when hint < 0.
  std::int32_t locate_from(std::int32_t hint, double x, double y) const;

  /// The triangles a disc of radius r (m) centred at (x, y) overlaps with positive area (the
  /// disc reaches into the triangle's interior), appended to `out` after clearing it, each once.
  void triangles_overlapping_disc(double x, double y, double r,
                                  std::vector<std::int32_t>& out) const;

  /// The triangles whose bounding box meets the box [x0, x1] x [y0, y1] (m), each once: the
  /// candidates for any shape inside that box.
  void candidates_in_box(double x0, double y0, double x1, double y1,
                         std::vector<std::int32_t>& out) const;

  const coupler::CouplingMesh& mesh() const { return mesh_; }
  /// Vertex k (0..2) of triangle t, m.
  double vx(std::int32_t t, int k) const {
    return tri_xy_[6 * static_cast<std::size_t>(t) + 2 * k];
  }
  double vy(std::int32_t t, int k) const {
    return tri_xy_[6 * static_cast<std::size_t>(t) + 2 * k + 1];
  }
  /// The lines of triangle t's edges k = 0..2 (vertex k to k+1) as (nx, ny, c), with (nx, ny)
  /// the unit inward normal: nx x + ny y + c is the signed distance (m) of (x, y) from the
  /// edge's line, positive on the triangle's side. 9 values.
  const double* edge_lines(std::int32_t t) const {
    return &edge_lines_[9 * static_cast<std::size_t>(t)];
  }
  /// The angles (rad, atan2) of the unit inward normals of triangle t's edges k = 0..2: the
  /// exact disc-triangle area then needs one acos per edge line that cuts the disc, no atan2.
  const double* edge_angles(std::int32_t t) const {
    return &edge_angles_[3 * static_cast<std::size_t>(t)];
  }
  /// The triangle across edge k (vertex k to k+1) of triangle t, or -1 on the mesh boundary.
  std::int32_t neighbour(std::int32_t t, int k) const {
    return neighbours_[3 * static_cast<std::size_t>(t) + k];
  }

  /// The mesh node at vertex k (0..2) of triangle t.
  std::int32_t node(std::int32_t t, int k) const {
    return mesh_.triangles[3 * static_cast<std::size_t>(t) + k];
  }
  /// The triangles around an interior node, counter-clockwise: fan entries [fan_begin(v),
  /// fan_end(v)), empty for a node on the mesh boundary (whose fan does not close). Entry i is
  /// triangle fan_triangle(i) with v at its vertex fan_slot(i); its angle at v runs from the
  /// unit ray (fan_ray_x(i), fan_ray_y(i)) towards the next entry's ray (the last entry's to the
  /// first's) and spans fan_angle(i) rad.
  std::uint32_t fan_begin(std::int32_t v) const { return fan_start_[static_cast<std::size_t>(v)]; }
  std::uint32_t fan_end(std::int32_t v) const {
    return fan_start_[static_cast<std::size_t>(v) + 1];
  }
  std::int32_t fan_triangle(std::uint32_t i) const { return fan_tri_[i]; }
  int fan_slot(std::uint32_t i) const { return fan_slot_[i]; }
  double fan_ray_x(std::uint32_t i) const { return fan_ray_[2 * static_cast<std::size_t>(i)]; }
  double fan_ray_y(std::uint32_t i) const { return fan_ray_[2 * static_cast<std::size_t>(i) + 1]; }
  double fan_angle(std::uint32_t i) const { return fan_angle_[i]; }

private:
  void build_fans();
  const coupler::CouplingMesh& mesh_;
  std::vector<double> tri_xy_;           // 6 per triangle, counter-clockwise vertices
  std::vector<double> edge_lines_;       // 9 per triangle: see edge_lines()
  std::vector<double> edge_angles_;      // 3 per triangle: see edge_angles()
  std::vector<std::int32_t> neighbours_; // 3 per triangle: see neighbour()
  std::vector<std::uint32_t> fan_start_; // CSR by node: see fan_begin()
  std::vector<std::int32_t> fan_tri_;
  std::vector<std::uint8_t> fan_slot_;
  std::vector<double> fan_ray_, fan_angle_; // 2 and 1 per fan entry
  double x0_ = 0, y0_ = 0;                  // m, lower-left corner of the grid
  double bw_ = 1, bh_ = 1;                  // m, bucket size
  int nx_ = 1, ny_ = 1;
  std::vector<std::uint32_t> start_; // CSR: bucket b holds items_[start_[b] .. start_[b+1])
  std::vector<std::int32_t> items_;
};

} // namespace dem::coupling
