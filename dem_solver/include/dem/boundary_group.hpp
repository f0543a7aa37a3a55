#pragma once
/// Rigid boundary groups (the paper's in-situ stress): a set of particles that moves as one
/// rigid body in translation under a constant applied force, with rotation locked and
/// optionally only along a fixed direction. The members are integrated as one body: their
/// forces are summed with the applied force (and projected on the direction), and each member
/// gets the share m_i / M of the total, so all have the same acceleration and never separate.

#include "dem/particles.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace dem {

/// A region that selects particles by centre.
struct Region {
  enum class Kind { Box, Sector } kind = Kind::Box;
  double xmin = 0.0, xmax = 0.0, ymin = 0.0, ymax = 0.0; ///< m, Box
  double cx = 0.0, cy = 0.0;                             ///< m, Sector centre
  double r_min = 0.0, r_max = 0.0;                       ///< m, Sector radii
  /// rad, Sector angles counter-clockwise from +x; a full ring is [0, 2 pi).
  double angle_min = 0.0, angle_max = 6.283185307179586;
  bool contains(double x, double y) const;
};

struct BoundaryGroup {
  std::string name;
  std::vector<std::int64_t> ids;       ///< members (filled from `region` when empty)
  double force_x = 0.0, force_y = 0.0; ///< N, constant applied force on the whole group
  /// Unit direction of motion; (0, 0) = free translation.
  double dir_x = 0.0, dir_y = 0.0;
  /// Members by region instead of ids: System::setup selects them when `ids` is empty.
  bool by_region = false;
  Region region;
  /// N, a force of this magnitude towards the sector's centre along its bisector, with that
  /// as the direction of motion (arcs of a ring pushed radially); 0 = use force_x, force_y.
  double radial_force = 0.0;
  std::vector<std::uint32_t> index; ///< storage indices of `ids`, valid after refresh_indices

  /// Fills `ids` with the particles whose centre lies in `r`, in id order.
  void select(const Particles& p, const Region& r);
  void refresh_indices(const Particles& p);
  /// Replaces the members' forces by their share of the group's total (rotation locked).
  void apply(Particles& p) const;
  /// J, work of the applied force over the drift just done (velocity * dt).
  double drift_work(const Particles& p, double dt) const;
};

} // namespace dem
