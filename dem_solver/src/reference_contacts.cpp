// The plain reference: one contact evaluated straight from the ContactLaw with run-time
// switches, an all-pairs loop, and the contact list for output. The fast kernels are tested
// against it (tests/unit/dem_kernel_test.cpp).

#include "contact/catalogue.hpp"
#include "dem/polygon_contact.hpp"
#include "dem/system.hpp"

#include <cmath>
#include <unordered_map>

namespace dem {

namespace {

struct Plain {
  double fn = 0, ft = 0, fx = 0, fy = 0, ti = 0, tj = 0;
};

Plain plain_contact(const ContactLaw& law, double nx, double ny, double delta, double r_eff,
                    double m_eff, double ri, double rj, double dvx, double dvy, double wi,
                    double wj, double shear) {
  Plain out;
  // Each sub-model's plain form, picked at run time (catalogue.hpp), from the ContactLaw.
  double stiffness;
  const double fel = contact::with_normal(law, [&](auto m) {
    return decltype(m)::type::reference_force(law, delta, r_eff, stiffness);
  });
  const double c = contact::with_damping(
      law, [&](auto m) { return decltype(m)::type::reference_coefficient(law, m_eff, stiffness); });
  const double vn = dvx * nx + dvy * ny;
  out.fn = fel - c * vn;
  const double vt = dvx * -ny + dvy * nx - (wi * ri + wj * rj); // along t = (-ny, nx)
  out.ft = contact::with_tangential(law, [&](auto m) {
    return decltype(m)::type::reference_force(law, shear, vt, out.fn, m_eff);
  });
  out.fx = out.fn * nx - out.ft * ny;
  out.fy = out.fn * ny + out.ft * nx;
  out.ti = -ri * out.ft;
  out.tj = -rj * out.ft;
  const double m = contact::with_rolling(law, [&](auto model) {
    return decltype(model)::type::reference_torque(law, wi - wj, out.fn, r_eff);
  });
  out.ti += m;
  out.tj -= m;
  return out;
}

std::uint64_t key_of(std::int64_t a, std::int64_t b) {
  return (static_cast<std::uint64_t>(std::min(a, b)) << 32) |
         static_cast<std::uint64_t>(std::max(a, b));
}

} // namespace

void System::reference_forces(std::vector<double>& fx, std::vector<double>& fy,
                              std::vector<double>& torque) const {
  const std::size_t n = p_.size();
  std::unordered_map<std::uint64_t, double> shear;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::uint32_t e = nl_.offset[i]; e < nl_.offset[i + 1]; ++e) {
      shear[key_of(p_.id[i], p_.id[nl_.other[e]])] = nl_.shear[e];
    }
  }
  fx.assign(n, 0.0);
  fy.assign(n, 0.0);
  torque.assign(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    fx[i] = p_.mass[i] * settings_.gravity_x;
    fy[i] = p_.mass[i] * settings_.gravity_y;
  }
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) {
      double dx = p_.x[i] - p_.x[j], dy = p_.y[i] - p_.y[j];
      if (domain_.periodic_x) {
        dx -= domain_.lx() * std::round(dx / domain_.lx());
      }
      if (domain_.periodic_y) {
        dy -= domain_.ly() * std::round(dy / domain_.ly());
      }
      const double r = std::hypot(dx, dy), rsum = p_.radius[i] + p_.radius[j];
      if (r >= rsum || p_.apart(i, j)) {
        continue;
      }
      auto it = shear.find(key_of(p_.id[i], p_.id[j]));
      const Plain c = plain_contact(
          law_, dx / r, dy / r, rsum - r, p_.radius[i] * p_.radius[j] / rsum,
          1.0 / (p_.inv_mass[i] + p_.inv_mass[j]), p_.radius[i], p_.radius[j], p_.vx[i] - p_.vx[j],
          p_.vy[i] - p_.vy[j], p_.omega[i], p_.omega[j], it == shear.end() ? 0.0 : it->second);
      fx[i] += c.fx;
      fy[i] += c.fy;
      torque[i] += c.ti;
      fx[j] -= c.fx;
      fy[j] -= c.fy;
      torque[j] += c.tj;
    }
  }
  for (std::size_t k = 0; k < nl_.wall_particle.size(); ++k) {
    const std::uint32_t i = nl_.wall_particle[k];
    double d, nx, ny;
    walls_[nl_.wall_index[k]].closest(p_.x[i], p_.y[i], d, nx, ny);
    if (d >= p_.radius[i]) {
      continue;
    }
    const Plain c =
        plain_contact(law_, nx, ny, p_.radius[i] - d, p_.radius[i], p_.mass[i], p_.radius[i], 0.0,
                      p_.vx[i], p_.vy[i], p_.omega[i], 0.0, nl_.wall_shear[k]);
    fx[i] += c.fx;
    fy[i] += c.fy;
    torque[i] += c.ti;
  }
}

std::size_t System::disc_contacts() const {
  std::size_t n = 0;
  for (std::size_t i = 0; i < p_.size(); ++i) {
    for (std::uint32_t e = nl_.offset[i]; e < nl_.offset[i + 1]; ++e) {
      const std::uint32_t j = nl_.other[e];
      double dx, dy;
      nl_.separation(p_, i, e, dx, dy);
      const double rsum = p_.radius[i] + p_.radius[j];
      n += dx * dx + dy * dy < rsum * rsum ? 1 : 0;
    }
  }
  return n;
}

std::vector<ContactRecord> System::contacts() const {
  std::vector<ContactRecord> out;
  OverlapScratch scratch;
  OverlapGeometry g;
  // A polygon contact as the kernel sees it (polygon_contact.hpp): the area spring is a linear
  // spring of stiffness k_n chord / L_c on the equivalent depth area / chord.
  auto polygon_record = [&](std::size_t i, std::int64_t other, double l_c, double m_eff, double dvx,
                            double dvy, double wj, double shear) {
    ContactLaw law = law_;
    law.kn = law_.kn * g.chord / l_c;
    const double depth = g.area / g.chord;
    const double lever = std::hypot(g.px - p_.x[i], g.py - p_.y[i]);
    const Plain c = plain_contact(law, g.nx, g.ny, depth, 0.5 * l_c, m_eff, lever, 0.0, dvx, dvy,
                                  p_.omega[i], wj, shear);
    out.push_back({p_.id[i], other, c.fn, c.ft, g.nx, g.ny, g.px, g.py, depth});
  };
  for (std::size_t i = 0; i < p_.size(); ++i) {
    for (std::uint32_t e = nl_.offset[i]; e < nl_.offset[i + 1]; ++e) {
      const std::uint32_t j = nl_.other[e];
      double dx, dy;
      nl_.separation(p_, i, e, dx, dy);
      const double r = std::hypot(dx, dy), rsum = p_.radius[i] + p_.radius[j];
      if (r >= rsum) {
        continue;
      }
      if (p_.shape[i] == ShapeKind::Polygon || p_.shape[j] == ShapeKind::Polygon) {
        const double sx = p_.x[i] - p_.x[j] - dx, sy = p_.y[i] - p_.y[j] - dy;
        if (particle_overlap(p_, i, j, sx, sy, g, scratch)) {
          polygon_record(i, p_.id[j], rsum, 1.0 / (p_.inv_mass[i] + p_.inv_mass[j]),
                         p_.vx[i] - p_.vx[j], p_.vy[i] - p_.vy[j], p_.omega[j], nl_.shear[e]);
        }
        continue;
      }
      const double nx = dx / r, ny = dy / r, delta = rsum - r;
      const Plain c = plain_contact(law_, nx, ny, delta, p_.radius[i] * p_.radius[j] / rsum,
                                    1.0 / (p_.inv_mass[i] + p_.inv_mass[j]), p_.radius[i],
                                    p_.radius[j], p_.vx[i] - p_.vx[j], p_.vy[i] - p_.vy[j],
                                    p_.omega[i], p_.omega[j], nl_.shear[e]);
      const double reach = p_.radius[i] - 0.5 * delta;
      out.push_back({p_.id[i], p_.id[j], c.fn, c.ft, nx, ny, p_.x[i] - reach * nx,
                     p_.y[i] - reach * ny, delta});
    }
  }
  for (std::size_t k = 0; k < nl_.wall_particle.size(); ++k) {
    const std::uint32_t i = nl_.wall_particle[k];
    double d, nx, ny;
    walls_[nl_.wall_index[k]].closest(p_.x[i], p_.y[i], d, nx, ny);
    if (d >= p_.radius[i]) {
      continue;
    }
    if (p_.shape[i] == ShapeKind::Polygon) {
      if (wall_overlap(p_, i, walls_[nl_.wall_index[k]], g, scratch)) {
        polygon_record(i, -static_cast<std::int64_t>(nl_.wall_index[k]) - 1, 2.0 * p_.radius[i],
                       p_.mass[i], p_.vx[i], p_.vy[i], 0.0, nl_.wall_shear[k]);
      }
      continue;
    }
    const Plain c =
        plain_contact(law_, nx, ny, p_.radius[i] - d, p_.radius[i], p_.mass[i], p_.radius[i], 0.0,
                      p_.vx[i], p_.vy[i], p_.omega[i], 0.0, nl_.wall_shear[k]);
    out.push_back({p_.id[i], -static_cast<std::int64_t>(nl_.wall_index[k]) - 1, c.fn, c.ft, nx, ny,
                   p_.x[i] - d * nx, p_.y[i] - d * ny, p_.radius[i] - d});
  }
  return out;
}

} // namespace dem
