#include "dem/boundary_group.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <stdexcept>

namespace dem {

bool Region::contains(double px, double py) const {
  if (kind == Kind::Box) {
    return px >= xmin && px <= xmax && py >= ymin && py <= ymax;
  }
  const double dx = px - cx, dy = py - cy, r = std::hypot(dx, dy);
  if (r < r_min || r > r_max) {
    return false;
  }
  const double two_pi = 2.0 * std::numbers::pi;
  // Angles measured from angle_min, so a sector may straddle the +x axis.
  double a = std::atan2(dy, dx) - angle_min;
  a -= two_pi * std::floor(a / two_pi);
  return a <= angle_max - angle_min;
}

void BoundaryGroup::select(const Particles& p, const Region& r) {
  ids.clear();
  for (std::size_t k = 0; k < p.size(); ++k) {
    if (r.contains(p.x[k], p.y[k])) {
      ids.push_back(p.id[k]);
    }
  }
  std::sort(ids.begin(), ids.end());
}

void BoundaryGroup::refresh_indices(const Particles& p) {
  const std::vector<std::size_t> at = p.index_of_ids();
  index.clear();
  for (std::int64_t id : ids) {
    if (id >= 0 && static_cast<std::size_t>(id) < at.size() &&
        at[static_cast<std::size_t>(id)] < p.size()) {
      index.push_back(static_cast<std::uint32_t>(at[static_cast<std::size_t>(id)]));
    }
  }
  if (index.size() != ids.size()) { // members removed (e.g. by the sink) leave the group
    std::vector<std::int64_t> kept;
    for (std::uint32_t k : index) {
      kept.push_back(p.id[k]);
    }
    ids = kept;
  }
}

double BoundaryGroup::ramp(double t) const {
  if (!(ramp_time > 0.0)) {
    return 1.0;
  }
  return std::clamp(t / ramp_time, 0.0, 1.0);
}

double BoundaryGroup::apply(Particles& p, double t) const {
  const double s = ramp(t);
  double fx = s * force_x, fy = s * force_y, mass = 0.0;
  for (std::uint32_t k : index) {
    fx += p.fx[k];
    fy += p.fy[k];
    mass += p.mass[k];
  }
  double stopped_energy = 0.0;
  if (dir_x != 0.0 || dir_y != 0.0) { // the constraint takes the rest
    double along = fx * dir_x + fy * dir_y;
    if (at_stop() && along > 0.0) {
      along = 0.0; // the stop holds the group: it can only move back out
    }
    fx = along * dir_x;
    fy = along * dir_y;
    if (at_stop() && !index.empty()) {
      const std::uint32_t r = index.front(); // all members share one velocity
      const double v = p.vx[r] * dir_x + p.vy[r] * dir_y;
      if (v > 0.0) { // an inelastic stop: the inward velocity goes, its energy is dissipated
        for (std::uint32_t k : index) {
          stopped_energy += 0.5 * p.mass[k] * v * v;
          p.vx[k] -= v * dir_x;
          p.vy[k] -= v * dir_y;
        }
      }
    }
  }
  for (std::uint32_t k : index) {
    const double share = p.mass[k] / mass;
    p.fx[k] = share * fx;
    p.fy[k] = share * fy;
    p.torque[k] = 0.0;
    p.omega[k] = 0.0;
  }
  return stopped_energy;
}

double BoundaryGroup::drift(const Particles& p, double dt, double t) {
  if (index.empty()) {
    return 0.0;
  }
  const std::uint32_t k = index.front(); // all members share one velocity
  travelled += dt * (p.vx[k] * dir_x + p.vy[k] * dir_y);
  const double s = ramp(t);
  return dt * s * (force_x * p.vx[k] + force_y * p.vy[k]);
}

double ReleasedSupport::share(double t) const {
  if (!(release_time > 0.0)) {
    return 0.0;
  }
  return std::clamp(1.0 - t / release_time, 0.0, 1.0);
}

void ReleasedSupport::refresh_indices(const Particles& p) {
  const std::vector<std::size_t> at = p.index_of_ids();
  index.assign(ids.size(), UINT32_MAX);
  for (std::size_t k = 0; k < ids.size(); ++k) {
    const auto id = static_cast<std::size_t>(ids[k]);
    if (ids[k] >= 0 && id < at.size() && at[id] < p.size()) {
      index[k] = static_cast<std::uint32_t>(at[id]);
    }
  }
}

void ReleasedSupport::apply(Particles& p, double t) const {
  const double s = share(t);
  if (s == 0.0) {
    return;
  }
  for (std::size_t k = 0; k < index.size(); ++k) {
    if (index[k] != UINT32_MAX) {
      p.fx[index[k]] += s * fx[k];
      p.fy[index[k]] += s * fy[k];
    }
  }
}

double ReleasedSupport::drift_work(const Particles& p, double dt, double t) const {
  const double s = share(t);
  double w = 0.0;
  if (s > 0.0) {
    for (std::size_t k = 0; k < index.size(); ++k) {
      if (index[k] != UINT32_MAX) {
        w += fx[k] * p.vx[index[k]] + fy[k] * p.vy[index[k]];
      }
    }
  }
  return dt * s * w;
}

} // namespace dem
