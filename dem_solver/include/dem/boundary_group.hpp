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
  /// s, the applied force grows linearly from 0 at t = 0 to its full value at t = ramp_time
  /// (0 = full from the start), so a load is brought in without a shock.
  double ramp_time = 0.0;
  /// m, a stop: once the group has moved this far along its direction it moves no further
  /// inwards (0 = no stop). The paper's boundary particles model the far field; they must not
  /// be swept into the hole once the material in front of them has gone.
  double travel = 0.0;
  double travelled = 0.0;           ///< m, displacement along the direction since the start
  std::vector<std::uint32_t> index; ///< storage indices of `ids`, valid after refresh_indices

  /// The share of the applied force at time t (s): min(1, t / ramp_time).
  double ramp(double t) const;
  /// True while the group rests against its stop.
  bool at_stop() const { return travel > 0.0 && travelled >= travel; }

  /// Fills `ids` with the particles whose centre lies in `r`, in id order.
  void select(const Particles& p, const Region& r);
  void refresh_indices(const Particles& p);
  /// Replaces the members' forces by their share of the group's total (rotation locked), the
  /// applied force taken at its ramped value at time t. At the stop the inward part of the
  /// total force and of the velocity are removed; returns the kinetic energy that took (J).
  double apply(Particles& p, double t) const;
  /// J, work of the applied force at time t over the drift just done (velocity * dt); adds the
  /// drift to `travelled`.
  double drift(const Particles& p, double dt, double t);
};

/// A support taken away gradually: fixed forces on particles (by id) that fall linearly to zero
/// over `release_time` — the wall that held the hole while the packing was loaded, replaced
/// by the forces it exerted and released, as drilling a perforation unloads the rock around
/// it without a shock.
struct ReleasedSupport {
  std::vector<std::int64_t> ids;
  std::vector<double> fx, fy;       ///< N, the full forces, one per id
  double release_time = 0.0;        ///< s; 0 = gone from the start
  std::vector<std::uint32_t> index; ///< storage index per id (UINT32_MAX: removed)

  bool empty() const { return ids.empty(); }
  /// The share still held at time t (s): max(0, 1 - t / release_time).
  double share(double t) const;
  void refresh_indices(const Particles& p);
  /// Adds the held forces at time t to p.fx, p.fy.
  void apply(Particles& p, double t) const;
  /// J, their work over the drift just done (velocity * dt).
  double drift_work(const Particles& p, double dt, double t) const;
};

} // namespace dem
