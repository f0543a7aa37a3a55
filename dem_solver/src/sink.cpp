#include "dem/sink.hpp"

#include "dem/polygon_contact.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace dem {

bool DomainLimit::outside(double px, double py) const {
  switch (kind) {
  case Kind::Box:
    return px < xmin || px > xmax || py < ymin || py > ymax;
  case Kind::Circle:
    return std::hypot(px - cx, py - cy) > radius;
  default:
    return false;
  }
}

namespace {

// Distance (m) from (x, y) to the convex counter-clockwise polygon, 0 inside it.
double distance_to_polygon(const std::vector<double>& vx, const std::vector<double>& vy, double x,
                           double y) {
  bool inside = true;
  double best = std::numeric_limits<double>::infinity();
  const std::size_t n = vx.size();
  for (std::size_t k = 0, l = n - 1; k < n; l = k++) {
    const double ex = vx[k] - vx[l], ey = vy[k] - vy[l], len2 = ex * ex + ey * ey;
    if (ex * (y - vy[l]) - ey * (x - vx[l]) < 0.0) {
      inside = false; // right of a counter-clockwise edge
    }
    const double t =
        len2 > 0.0 ? std::clamp(((x - vx[l]) * ex + (y - vy[l]) * ey) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, std::hypot(x - vx[l] - t * ex, y - vy[l] - t * ey));
  }
  return inside ? 0.0 : best;
}

} // namespace

const char* to_string(RemovalReason r) {
  return r == RemovalReason::Sink ? "sink" : "left_domain";
}

std::size_t mark_removals(const Particles& p, const Sink& sink, const DomainLimit& limit,
                          double time, std::vector<char>& gone, std::vector<Removal>& log) {
  gone.assign(p.size(), 0);
  std::size_t n = 0;
  std::vector<double> vx, vy;
  // Touching: a disc, or a polygon's shape (not its bounding circle, which reaches past the
  // corners: a bonded grain resting at the hole's wall is not in the perforation).
  auto touches_sink = [&](std::size_t k) {
    const double d = std::hypot(p.x[k] - sink.x, p.y[k] - sink.y);
    if (!(d < sink.radius + p.radius[k])) {
      return false;
    }
    if (p.shape[k] != ShapeKind::Polygon) {
      return true;
    }
    world_vertices(p, k, 0.0, 0.0, vx, vy);
    return distance_to_polygon(vx, vy, sink.x, sink.y) < sink.radius;
  };
  for (std::size_t k = 0; k < p.size(); ++k) {
    RemovalReason why;
    if (sink.enabled && touches_sink(k)) {
      why = RemovalReason::Sink;
    } else if (limit.outside(p.x[k], p.y[k])) {
      why = RemovalReason::LeftDomain;
    } else {
      continue;
    }
    gone[k] = 1;
    ++n;
    log.push_back(Removal{time, p.id[k], p.mass[k], p.radius[k], p.shape[k], why});
  }
  return n;
}

} // namespace dem
