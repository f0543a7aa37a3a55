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
  const std::size_t np = p.size();
  gone.assign(np, 0);
  // Touching: a disc, or a polygon's shape (not its bounding circle, which reaches past the
  // corners: a bonded grain resting at the hole's wall is not in the perforation). The box
  // around the sink decides first: hypot(dx, dy) >= max(|dx|, |dy|), so it turns away only
  // grains the distance would, and the distance is taken for the few near the sink.
  auto touches_sink = [&](std::size_t k, std::vector<double>& vx, std::vector<double>& vy) {
    const double dx = p.x[k] - sink.x, dy = p.y[k] - sink.y, reach = sink.radius + p.radius[k];
    if (!(std::abs(dx) < reach && std::abs(dy) < reach) || !(std::hypot(dx, dy) < reach)) {
      return false;
    }
    if (p.shape[k] != ShapeKind::Polygon) {
      return true;
    }
    world_vertices(p, k, 0.0, 0.0, vx, vy);
    return distance_to_polygon(vx, vy, sink.x, sink.y) < sink.radius;
  };
  // In tasks: this runs every step in the step's single, where the team's other threads wait.
  const std::size_t chunk = 4096, n_chunks = (np + chunk - 1) / chunk;
  std::vector<std::size_t> marked(n_chunks, 0);
#pragma omp taskloop grainsize(1) default(shared) if (n_chunks > 1)
  for (std::size_t c = 0; c < n_chunks; ++c) {
    std::vector<double> vx, vy;
    for (std::size_t k = c * chunk; k < std::min(np, (c + 1) * chunk); ++k) {
      if (sink.enabled && touches_sink(k, vx, vy)) {
        gone[k] = 1 + static_cast<char>(RemovalReason::Sink);
      } else if (limit.outside(p.x[k], p.y[k])) {
        gone[k] = 1 + static_cast<char>(RemovalReason::LeftDomain);
      } else {
        continue;
      }
      ++marked[c];
    }
  }
  std::size_t n = 0;
  for (const std::size_t m : marked) {
    n += m;
  }
  for (std::size_t k = 0; k < np && n > 0; ++k) { // the records in storage order
    if (gone[k] != 0) {
      const auto why = static_cast<RemovalReason>(gone[k] - 1);
      log.push_back(Removal{time, p.id[k], p.mass[k], p.radius[k], p.shape[k], why});
      gone[k] = 1;
    }
  }
  return n;
}

} // namespace dem
