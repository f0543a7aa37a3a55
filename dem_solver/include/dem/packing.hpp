#pragma once
/// Packings: N discs with radii uniform in [radius_min, radius_max], placed at random without
/// overlap in a box or an annulus, then brought to a dense settled state by gravity or by
/// isotropic compression (radius growth). The same seed gives the same packing.

#include "dem/system.hpp"

#include <cstdint>
#include <string>

namespace dem {

struct PackingSpec {
  std::int64_t n = 1000;
  double radius_min = 4e-4, radius_max = 6e-4; ///< m
  enum class Region { Box, Annulus } region = Region::Box;
  double center_x = 0.0, center_y = 0.0;          ///< m, annulus
  double inner_radius = 0.0, outer_radius = 0.05; ///< m, annulus
  enum class Method { Gravity, Compression } method = Method::Gravity;
  std::uint64_t seed = 1;
  std::int64_t settle_steps = 20000;
  /// Shape distribution: this fraction of the grains are superquadric polygons (the rest
  /// discs), each with b/a, exponent m and vertex count n drawn uniformly from the ranges and
  /// scaled so its bounding radius is the drawn radius. Polygons need method = gravity in a
  /// box (line walls); 0 leaves disc packings exactly as they were.
  double polygon_fraction = 0.0;
  double aspect_min = 1.0, aspect_max = 1.0;     ///< b/a
  double exponent_min = 2.0, exponent_max = 2.0; ///< m >= 1
  int vertices_min = 6, vertices_max = 6;        ///< n >= 3
  /// What a polygon's drawn radius is: its bounding radius, or its area-equivalent radius
  /// (area pi r^2: the mass of the disc of that radius, for comparisons at equal grain size).
  enum class PolygonRadius { Bounding, Equivalent };
  PolygonRadius polygon_radius = PolygonRadius::Bounding;
};

struct PackingResult {
  Particles particles;
  std::vector<Wall> walls;           ///< the annulus' segments (empty for a box)
  std::int64_t steps = 0;            ///< steps spent
  double kinetic_per_particle = 0.0; ///< J at the end
  double solid_fraction = 0.0;       ///< of the region (box: of the bounding box of the grains)
};

/// Walls of an annulus: `segments` chords per circle, the inner one facing out.
std::vector<Wall> annulus_walls(double cx, double cy, double r_in, double r_out, int segments);

/// Places and settles. `law`, `settings` (gravity, thickness, threads), `domain` and `walls`
/// are the case's; the packing adds local damping while it settles. Throws InputError when the
/// discs cannot be placed (the region is too small).
PackingResult make_packing(const PackingSpec& spec, const ContactLaw& law, Settings settings,
                           const Domain& domain, std::vector<Wall> walls, double density);

} // namespace dem
