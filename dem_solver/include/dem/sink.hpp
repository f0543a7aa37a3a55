#pragma once
/// The sink (the perforation): a fixed disc that removes every particle touching it (a polygon by
/// its shape, not its bounding circle), and the
/// domain limit outside of which particles are removed as having left the domain. Each removal
/// is recorded, so the mass inventory initial = remaining + produced + left is exact.

#include "dem/particles.hpp"

#include <cstdint>
#include <vector>

namespace dem {

struct Sink {
  bool enabled = false;
  double x = 0.0, y = 0.0; ///< m, centre
  double radius = 0.0;     ///< m
};

/// Particles whose centre leaves this box or circle are removed (reason left_domain).
struct DomainLimit {
  enum class Kind { None, Box, Circle } kind = Kind::None;
  double xmin = 0.0, xmax = 0.0, ymin = 0.0, ymax = 0.0; ///< m, Box
  double cx = 0.0, cy = 0.0, radius = 0.0;               ///< m, Circle
  bool outside(double x, double y) const;
};

enum class RemovalReason : std::uint8_t { Sink = 0, LeftDomain = 1 };

struct Removal {
  double time; ///< s
  std::int64_t id;
  double mass;   ///< kg
  double radius; ///< m, bounding radius
  ShapeKind shape;
  RemovalReason reason;
};

const char* to_string(RemovalReason r);

/// Marks the particles to remove (1) under the sink and the domain limit and appends their
/// records, in storage order. Returns the number marked.
std::size_t mark_removals(const Particles& p, const Sink& sink, const DomainLimit& limit,
                          double time, std::vector<char>& gone, std::vector<Removal>& log);

} // namespace dem
