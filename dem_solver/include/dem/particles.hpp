#pragma once
/// Particle storage: structure of arrays, in an order the solver may change at any neighbour
/// rebuild (cell sort for locality). A particle's identity is its `id`, never its index.

#include "dem/polygon.hpp"

#include <cstddef>
#include <cstdint>
#include <vector>

namespace dem {

/// The shape behind a particle. The broad phase only sees the bounding radius; each pair of
/// shapes has its own contact routine (polygon_contact.hpp).
enum class ShapeKind : std::uint8_t { Disc = 0, Polygon = 1 };

struct Particles {
  std::vector<std::int64_t> id;    ///< stable identity, unique
  std::vector<ShapeKind> shape;    ///< which contact routine applies
  std::vector<double> x, y;        ///< m, centre
  std::vector<double> vx, vy;      ///< m/s
  std::vector<double> theta;       ///< rad, counter-clockwise
  std::vector<double> omega;       ///< rad/s
  std::vector<double> fx, fy;      ///< N, total force of the last evaluation
  std::vector<double> torque;      ///< N m
  std::vector<double> radius;      ///< m, the bounding radius (the disc radius for discs)
  std::vector<double> mass;        ///< kg (rho * pi r^2 * t for a disc)
  std::vector<double> inv_mass;    ///< 1/kg, 0 for a particle that does not move
  std::vector<double> inv_inertia; ///< 1/(kg m^2)
  /// N, a force applied on top of gravity and contacts (the fluid's); empty = none, so a dry
  /// scene pays nothing for it.
  std::vector<double> fx_ext, fy_ext;

  /// Polygon shapes (body frame), shared by the particles that use them.
  std::vector<Polygon> polygons;
  /// Index into `polygons` of the particle with id k (-1 or beyond the end: a disc). Keyed by
  /// id, not storage order, so re-sorts and removals leave it valid; empty in a disc scene.
  std::vector<std::int32_t> polygon_of_id;

  /// Rigid group of the particle with id k (-1 or beyond the end: none). Two particles of two
  /// different groups never interact (apart()); empty unless a scene has several groups.
  std::vector<std::int32_t> group_of_id;

  std::size_t size() const { return id.size(); }
  /// True when the particles at storage indices i and j belong to two different rigid groups.
  bool apart(std::size_t i, std::size_t j) const {
    const auto a = static_cast<std::size_t>(id[i]), b = static_cast<std::size_t>(id[j]);
    if (a >= group_of_id.size() || b >= group_of_id.size()) {
      return false;
    }
    return group_of_id[a] >= 0 && group_of_id[b] >= 0 && group_of_id[a] != group_of_id[b];
  }
  bool has_polygons() const { return !polygons.empty(); }
  /// Appends a polygonal grain of shape `polygons[shape_index]` (add the shape first),
  /// centroid at (px, py), rotated by `angle` (rad); mass density * area * thickness and
  /// inertia density * thickness * second moment. Defined in shape/polygon_particles.cpp.
  void add_polygon(std::int64_t pid, std::size_t shape_index, double px, double py, double angle,
                   double density, double thickness, double pvx = 0.0, double pvy = 0.0,
                   double pomega = 0.0);
  /// The polygon of the particle at storage index k, or nullptr for a disc.
  const Polygon* polygon_at(std::size_t k) const {
    const auto pid = static_cast<std::size_t>(id[k]);
    if (pid >= polygon_of_id.size() || polygon_of_id[pid] < 0) {
      return nullptr;
    }
    return &polygons[static_cast<std::size_t>(polygon_of_id[pid])];
  }
  /// Appends a disc of density `density` (kg/m^3) and thickness `thickness` (m).
  void add_disc(std::int64_t pid, double px, double py, double r, double density, double thickness,
                double pvx = 0.0, double pvy = 0.0, double pomega = 0.0);
  /// Reorders every array so that new index k holds old index perm[k]. `scratch` is reused.
  void permute(const std::vector<std::uint32_t>& perm, std::vector<double>& scratch);
  /// Erases the particles with gone[k] != 0 from every array, keeping the order of the rest.
  void remove(const std::vector<char>& gone);
  /// Bytes the arrays hold (their capacities; polygon outlines not counted).
  std::size_t bytes() const;
  /// Index of each id (for tests and output); O(N).
  std::vector<std::size_t> index_of_ids() const;
  /// Largest id + 1 (0 when empty).
  std::int64_t next_id() const;
};

} // namespace dem
