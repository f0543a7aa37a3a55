#include "dem/sink.hpp"

#include <cmath>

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

const char* to_string(RemovalReason r) {
  return r == RemovalReason::Sink ? "sink" : "left_domain";
}

std::size_t mark_removals(const Particles& p, const Sink& sink, const DomainLimit& limit,
                          double time, std::vector<char>& gone, std::vector<Removal>& log) {
  gone.assign(p.size(), 0);
  std::size_t n = 0;
  for (std::size_t k = 0; k < p.size(); ++k) {
    RemovalReason why;
    // Touching: the bounding circle reaches the sink (exact for discs).
    if (sink.enabled && std::hypot(p.x[k] - sink.x, p.y[k] - sink.y) < sink.radius + p.radius[k])
      why = RemovalReason::Sink;
    else if (limit.outside(p.x[k], p.y[k]))
      why = RemovalReason::LeftDomain;
    else
      continue;
    gone[k] = 1;
    ++n;
    log.push_back(Removal{time, p.id[k], p.mass[k], p.radius[k], p.shape[k], why});
  }
  return n;
}

} // namespace dem
