#pragma once
/// Particle storage: structure of arrays, in an order the solver may change at any neighbour
/// rebuild (cell sort for locality). A particle's identity is its `id`, never its index.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace dem {

/// The shape behind a particle. The broad phase only sees the bounding radius; each pair of
/// shapes has its own contact routine (shape.hpp). Discs only for now; polygons come next.
enum class ShapeKind : std::uint8_t { Disc = 0 };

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

  std::size_t size() const { return id.size(); }
  /// Appends a disc of density `density` (kg/m^3) and thickness `thickness` (m).
  void add_disc(std::int64_t pid, double px, double py, double r, double density, double thickness,
                double pvx = 0.0, double pvy = 0.0, double pomega = 0.0);
  /// Reorders every array so that new index k holds old index perm[k]. `scratch` is reused.
  void permute(const std::vector<std::uint32_t>& perm, std::vector<double>& scratch);
  /// Index of each id (for tests and output); O(N).
  std::vector<std::size_t> index_of_ids() const;
  /// Largest id + 1 (0 when empty).
  std::int64_t next_id() const;
};

} // namespace dem
