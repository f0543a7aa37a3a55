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
  graph_valid_ = false;
  const double dx = p.x[i] - p.x[j], dy = p.y[i] - p.y[j];
  bonds.push_back(Bond{p.id[i], p.id[j], i, j, std::hypot(dx, dy), p.theta[i] - p.theta[j], 0.0});
}

std::size_t BondSet::refresh_indices(const Particles& p) {
  graph_valid_ = false;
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

void BondSet::make_graph(std::size_t n_particles) {
  graph_start_.assign(n_particles + 1, 0);
  for (const Bond& b : bonds) {
    ++graph_start_[b.i + 1];
    ++graph_start_[b.j + 1];
  }
  for (std::size_t k = 0; k < n_particles; ++k) {
    graph_start_[k + 1] += graph_start_[k];
  }
  graph_entry_.resize(2 * bonds.size());
  std::vector<std::uint32_t> fill(graph_start_.begin(), graph_start_.end() - 1);
  for (std::size_t b = 0; b < bonds.size(); ++b) { // in bond order: each list ascending
    graph_entry_[fill[bonds[b].i]++] = static_cast<std::uint32_t>(2 * b);
    graph_entry_[fill[bonds[b].j]++] = static_cast<std::uint32_t>(2 * b + 1);
  }
  graph_valid_ = true;
}

// The bond arithmetic of add_forces' chunks, in one loop that adds each bond's forces as it
// goes. Written out twice: GCC fuses multiply-adds (by default) where the code around lets
// it, so a helper shared by both loops would change the last bits of every case with fewer
// than 8,192 bonds (case B's among them).
double BondSet::add_serial(Particles& p, double dt, double time, double lx, double ly,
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

double BondSet::add_forces(Particles& p, double dt, double time, double lx, double ly,
                           double& released, int threads) {
  // 1. Each bond's forces, in chunks of a fixed size (so the energy sums are the same on any
  // number of threads); 2. the forces added per particle in bond order (one thread: bond by
  // bond, which is the same order for every particle); 3. the breaks, in bond order.
  const std::size_t nb = bonds.size();
  const std::size_t n_chunks = std::clamp<std::size_t>(nb / 4096, 1, 64);
  if (n_chunks == 1) { // a small set: one loop, bond by bond, no buffers
    return add_serial(p, dt, time, lx, ly, released);
  }
  const auto lo = [&](std::size_t c) { return nb * c / n_chunks; };
  pull_.resize(nb);
  broke_.resize(nb);
  chunk_stored_.assign(n_chunks, 0.0);
  chunk_released_.assign(n_chunks, 0.0);
  chunk_broken_.assign(n_chunks, 0);
  const bool parallel = threads > 1;
  if (parallel &&
      (!graph_valid_ || graph_start_.size() != p.size() + 1 || graph_entry_.size() != 2 * nb)) {
    make_graph(p.size());
  }
#pragma omp parallel num_threads(threads) if (parallel)
  {
#pragma omp for schedule(static)
    for (std::size_t c = 0; c < n_chunks; ++c) {
      double stored = 0.0, gone = 0.0;
      std::size_t broken = 0;
      for (std::size_t b = lo(c); b < lo(c + 1); ++b) {
        Bond& bond = bonds[b];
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
        // Levers split the centre distance in the ratio of the radii, so that a rigid rotation
        // of the pair stretches no spring even when the bond spans a gap.
        const double ri = p.radius[i], rj = p.radius[j];
        const double li = dist * ri / (ri + rj), lj = dist * rj / (ri + rj);
        const double vt =
            (p.vx[i] - p.vx[j]) * tx + (p.vy[i] - p.vy[j]) * ty - p.omega[i] * li - p.omega[j] * lj;
        const double shear = bond.shear + vt * dt;
        const double stretch = dist - bond.rest_length;
        const double fn = law.kn * stretch; // tension positive
        const double ft = -law.kt * shear;  // on i along t
        const double phi = p.theta[i] - p.theta[j] - bond.rest_angle;
        const double energy =
            0.5 * (law.kn * stretch * stretch + law.kt * shear * shear + law.kr * phi * phi);
        if (fn > law.tensile_strength || std::abs(ft) > law.shear_strength) {
          const bool tensile = fn > law.tensile_strength;
          broke_[b] = static_cast<std::uint8_t>(
              1 + static_cast<int>(tensile ? BreakMode::Tensile : BreakMode::Shear));
          pull_[b].fx = tensile ? fn : std::abs(ft); // the force it broke at
          gone += energy;
          ++broken;
          continue; // broken before it acts: no force after the break
        }
        broke_[b] = 0;
        bond.shear = shear;
        stored += energy;
        const double moment = law.kr * phi; // on j, and its opposite on i
        pull_[b] = {-fn * nx + ft * tx, -fn * ny + ft * ty, -li * ft - moment, -lj * ft + moment};
      }
      chunk_stored_[c] = stored;
      chunk_released_[c] = gone;
      chunk_broken_[c] = broken;
    }
    if (parallel) { // each particle's bonds in bond order, as the loop below adds them
      const auto n = static_cast<std::ptrdiff_t>(p.size());
#pragma omp for schedule(static)
      for (std::ptrdiff_t k = 0; k < n; ++k) {
        for (std::uint32_t e = graph_start_[k]; e < graph_start_[k + 1]; ++e) {
          const std::uint32_t b = graph_entry_[e] >> 1;
          if (broke_[b] != 0) {
            continue;
          }
          const Pull& f = pull_[b];
          if ((graph_entry_[e] & 1) == 0) {
            p.fx[k] += f.fx;
            p.fy[k] += f.fy;
            p.torque[k] += f.ti;
          } else {
            p.fx[k] -= f.fx;
            p.fy[k] -= f.fy;
            p.torque[k] += f.tj;
          }
        }
      }
    }
  }
  if (!parallel) {
    for (std::size_t b = 0; b < nb; ++b) {
      if (broke_[b] != 0) {
        continue;
      }
      const Pull& f = pull_[b];
      const std::uint32_t i = bonds[b].i, j = bonds[b].j;
      p.fx[i] += f.fx;
      p.fy[i] += f.fy;
      p.fx[j] -= f.fx;
      p.fy[j] -= f.fy;
      p.torque[i] += f.ti;
      p.torque[j] += f.tj;
    }
  }
  double stored = 0.0;
  released = 0.0;
  std::size_t broken = 0;
  for (std::size_t c = 0; c < n_chunks; ++c) { // chunk order: thread-independent sums
    stored += chunk_stored_[c];
    released += chunk_released_[c];
    broken += chunk_broken_[c];
  }
  if (broken > 0) { // logged and dropped in bond order
    std::size_t k = 0;
    for (std::size_t b = 0; b < nb; ++b) {
      if (broke_[b] != 0) {
        breaks.push_back(BondBreak{time, bonds[b].id_i, bonds[b].id_j,
                                   static_cast<BreakMode>(broke_[b] - 1), pull_[b].fx});
        continue;
      }
      bonds[k++] = bonds[b];
    }
    bonds.resize(k);
    graph_valid_ = false;
  }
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
