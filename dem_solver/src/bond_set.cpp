#include "dem/bond_set.hpp"
#include "message_number.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace dem {

const char* to_string(BreakMode m) {
  return m == BreakMode::Tensile ? "tensile" : "shear";
}

void BondLaw::validate() const {
  if (!(kn > 0.0)) {
    throw std::invalid_argument("bonds.kn = " + message_number(kn) + " N/m: must be positive");
  }
  if (!(kt >= 0.0)) {
    throw std::invalid_argument("bonds.kt = " + message_number(kt) + " N/m: must be >= 0");
  }
  if (!(kr >= 0.0)) {
    throw std::invalid_argument("bonds.kr = " + message_number(kr) + " N m/rad: must be >= 0");
  }
  if (!(tensile_strength > 0.0)) {
    throw std::invalid_argument("bonds.tensile_strength = " + message_number(tensile_strength) +
                                " N: must be positive");
  }
  if (!(shear_strength > 0.0)) {
    throw std::invalid_argument("bonds.shear_strength = " + message_number(shear_strength) +
                                " N: must be positive");
  }
  if (!(gap_tolerance >= 0.0)) {
    throw std::invalid_argument("bonds.gap_tolerance = " + message_number(gap_tolerance) +
                                " m: must be >= 0");
  }
}

void BondSet::add(const Particles& p, std::uint32_t i, std::uint32_t j) {
  const double dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j];
  bonds.push_back(Bond{p.id[i], p.id[j], i, j, std::hypot(dx, dy), p.theta[i] - p.theta[j], 0.0});
}

std::size_t BondSet::refresh_indices(const Particles& p) {
  const std::vector<std::size_t> index = p.index_of_ids();
  const std::size_t n = p.size();
  auto find = [&](std::int64_t id) {
    return id >= 0 && static_cast<std::size_t>(id) < index.size()
               ? index[static_cast<std::size_t>(id)]
               : n;
  };
  const std::size_t before = bonds.size();
  std::size_t k = 0;
  for (const Bond& b : bonds) {
    const std::size_t i = find(b.id_i), j = find(b.id_j);
    if (i == n || j == n) {
      continue; // a removed particle takes its bonds with it
    }
    Bond kept = b;
    kept.i = static_cast<std::uint32_t>(i);
    kept.j = static_cast<std::uint32_t>(j);
    bonds[k++] = kept;
  }
  bonds.resize(k);
  return before - k;
}

double BondSet::add_forces(Particles& p, double dt, double time, double lx, double ly,
                           double& released) {
  double stored = 0.0;
  released = 0.0;
  std::size_t k = 0;
  for (std::size_t b = 0; b < bonds.size(); ++b) {
    Bond bond = bonds[b];
    const std::uint32_t i = bond.i, j = bond.j;
    double dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j];
    if (lx > 0.0) {
      dx -= lx * std::round(dx / lx);
    }
    if (ly > 0.0) {
      dy -= ly * std::round(dy / ly);
    }
    const double dist = std::hypot(dx, dy);
    const double nx = dx / dist, ny = dy / dist, tx = -ny, ty = nx;
    // Levers split the centre distance in the ratio of the radii, so that a rigid rotation of
    // the pair stretches no spring even when the bond spans a gap.
    const double ri = p.radius[i], rj = p.radius[j];
    const double li = dist * ri / (ri + rj), lj = dist * rj / (ri + rj);
    const double vt =
        (p.vx[i] - p.vx[j]) * tx + (p.vy[i] - p.vy[j]) * ty - p.omega[i] * li - p.omega[j] * lj;
    bond.shear += vt * dt;
    const double stretch = dist - bond.rest_length;
    const double fn = law.kn * stretch;     // tension positive
    const double ft = -law.kt * bond.shear; // on i along t
    const double phi = p.theta[i] - p.theta[j] - bond.rest_angle;
    const double energy =
        0.5 * (law.kn * stretch * stretch + law.kt * bond.shear * bond.shear + law.kr * phi * phi);
    if (fn > law.tensile_strength || std::abs(ft) > law.shear_strength) {
      const bool tensile = fn > law.tensile_strength;
      breaks.push_back(BondBreak{time, bond.id_i, bond.id_j,
                                 tensile ? BreakMode::Tensile : BreakMode::Shear,
                                 tensile ? fn : std::abs(ft)});
      released += energy;
      continue; // broken before it acts: no force after the break
    }
    stored += energy;
    const double fxi = -fn * nx + ft * tx, fyi = -fn * ny + ft * ty;
    const double moment = law.kr * phi; // on j, and its opposite on i
    p.fx[i] += fxi;
    p.fy[i] += fyi;
    p.fx[j] -= fxi;
    p.fy[j] -= fyi;
    p.torque[i] += -li * ft - moment;
    p.torque[j] += -lj * ft + moment;
    bonds[k++] = bond;
  }
  bonds.resize(k);
  return stored;
}

double BondSet::critical_time_step(double m_min, double inertia_min, double kn_contact,
                                   double kt_contact) const {
  if (!law.enabled() || !(m_min > 0.0) || !std::isfinite(m_min)) {
    return std::numeric_limits<double>::infinity();
  }
  // Two of the lightest particles, contact and bond springs in parallel: normal mode m/2,
  // shear with rotation m/6 (as for contacts), relative rotation I/2.
  double dt = 2.0 / std::sqrt((law.kn + kn_contact) / (0.5 * m_min));
  if (law.kt + kt_contact > 0.0) {
    dt = std::min(dt, 2.0 / std::sqrt((law.kt + kt_contact) / (m_min / 6.0)));
  }
  if (law.kr > 0.0 && inertia_min > 0.0 && std::isfinite(inertia_min)) {
    dt = std::min(dt, 2.0 / std::sqrt(law.kr / (0.5 * inertia_min)));
  }
  return dt;
}

bool BondSet::consistent(const Particles& p) const {
  for (const Bond& b : bonds) {
    if (b.i >= p.size() || b.j >= p.size() || b.i == b.j) {
      return false;
    }
    if (p.id[b.i] != b.id_i || p.id[b.j] != b.id_j) {
      return false;
    }
  }
  return true;
}

} // namespace dem
