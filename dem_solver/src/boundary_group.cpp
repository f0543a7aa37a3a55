#include "dem/boundary_group.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace dem {

bool Region::contains(double px, double py) const {
  if (kind == Kind::Box)
    return px >= xmin && px <= xmax && py >= ymin && py <= ymax;
  const double dx = px - cx, dy = py - cy, r = std::hypot(dx, dy);
  if (r < r_min || r > r_max)
    return false;
  const double two_pi = 2.0 * std::numbers::pi;
  // Angles measured from angle_min, so a sector may straddle the +x axis.
  double a = std::atan2(dy, dx) - angle_min;
  a -= two_pi * std::floor(a / two_pi);
  return a <= angle_max - angle_min;
}

void BoundaryGroup::select(const Particles& p, const Region& r) {
  ids.clear();
  for (std::size_t k = 0; k < p.size(); ++k)
    if (r.contains(p.x[k], p.y[k]))
      ids.push_back(p.id[k]);
  std::sort(ids.begin(), ids.end());
}

void BoundaryGroup::refresh_indices(const Particles& p) {
  const std::vector<std::size_t> at = p.index_of_ids();
  index.clear();
  for (std::int64_t id : ids)
    if (id >= 0 && static_cast<std::size_t>(id) < at.size() &&
        at[static_cast<std::size_t>(id)] < p.size())
      index.push_back(static_cast<std::uint32_t>(at[static_cast<std::size_t>(id)]));
  if (index.size() != ids.size()) { // members removed (e.g. by the sink) leave the group
    std::vector<std::int64_t> kept;
    for (std::uint32_t k : index)
      kept.push_back(p.id[k]);
    ids = kept;
  }
}

void BoundaryGroup::apply(Particles& p) const {
  double fx = force_x, fy = force_y, mass = 0.0;
  for (std::uint32_t k : index) {
    fx += p.fx[k];
    fy += p.fy[k];
    mass += p.mass[k];
  }
  if (dir_x != 0.0 || dir_y != 0.0) { // the constraint takes the rest
    const double along = fx * dir_x + fy * dir_y;
    fx = along * dir_x;
    fy = along * dir_y;
  }
  for (std::uint32_t k : index) {
    const double share = p.mass[k] / mass;
    p.fx[k] = share * fx;
    p.fy[k] = share * fy;
    p.torque[k] = 0.0;
    p.omega[k] = 0.0;
  }
}

double BoundaryGroup::drift_work(const Particles& p, double dt) const {
  if (index.empty())
    return 0.0;
  const std::uint32_t k = index.front(); // all members share one velocity
  return dt * (force_x * p.vx[k] + force_y * p.vy[k]);
}

} // namespace dem
