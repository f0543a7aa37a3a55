#pragma once
// A contact law composed of one normal, damping, tangential and rolling sub-model. The same
// evaluate() serves particle pairs and particle-wall contacts (wall: r_j = 0, w_j = 0).

#include "contact/catalogue.hpp"
#include "contact/rounding.hpp"
#include "contact/tally.hpp"
#include "dem/contact_law.hpp"

namespace dem::contact {

template <class Normal, class Damping, class Tangential, class Rolling> struct Law {
  using tangential_type = Tangential;
  Normal normal;
  Damping damping;
  Tangential tangential;
  Rolling rolling;

  /// Whether a contact keeps its last dashpot forces (normal, tangential), for the exact
  /// dissipation of velocity Verlet: only when there is a dashpot.
  static constexpr bool has_dashpot = Damping::active || Tangential::active;

  /// n = (nx, ny) unit from j to i; delta > 0 overlap (m); dv = v_i - v_j (m/s); w angular
  /// velocities (rad/s). Outputs the force on i (N) and the torques on i and j (N m).
  /// `dashpot` (optional): the contact's last normal and tangential dashpot forces (N),
  /// updated; with it the dashpot dissipation is the integrator's (mean force times the drift).
  /// `roll`: the contact's last rolling torque (N m), updated; needed when Rolling::active.
  /// Wall: the call is for a particle-wall contact (only the rounding of i's torque differs).
  template <bool Wall = false>
  inline void evaluate(double nx, double ny, double delta, double r_eff, double m_eff, double ri,
                       double rj, double dvx, double dvy, double wi, double wj, double dt,
                       double& shear, double& fx, double& fy, double& ti, double& tj, Tally& tally,
                       double* dashpot = nullptr, double* roll = nullptr) const {
    double stiffness, energy;
    double fn = normal.force(delta, r_eff, stiffness, energy);
    tally.elastic_normal += energy;
    if constexpr (Damping::active) {
      const double vn = dvx * nx + dvy * ny;
      const double c = damping.coefficient(m_eff, stiffness);
      const double fd = c * vn;
      fn -= fd;
      tally.dissipated_normal += dashpot ? 0.5 * (dashpot[0] + fd) * vn * dt : fd * vn * dt;
      if (dashpot) {
        dashpot[0] = fd;
      }
    }
    fx = fn * nx;
    fy = fn * ny;
    ti = 0.0;
    tj = 0.0;
    if constexpr (Tangential::active) {
      // Relative velocity of the contact points along t = (-ny, nx).
      const double vt = (nx * dvy - ny * dvx) - (wi * ri + wj * rj);
      const double ft =
          tangential.force(vt, fn, m_eff, dt, shear, tally.elastic_tangential,
                           tally.dissipated_tangential, dashpot ? dashpot + 1 : nullptr);
      fx -= ft * ny;
      fy += ft * nx;
      if constexpr (Rolling::active) {
        const double m = rolling.torque(wi - wj, fn, r_eff, dt, tally.dissipated_rolling, *roll);
        // Pinned (contact/rounding.hpp) as GCC compiled them when case B's outcomes were
        // measured (cases/sand_production/README.md): i's torque fused at a pair, not at a
        // wall; j's not. Left to the compiler, an edit elsewhere in a kernel moved them.
        ti = Wall ? rounded(-ri * ft) + m : fused_multiply_add(-ri, ft, m);
        tj = rounded(-rj * ft) - m;
      } else {
        ti = -ri * ft;
        tj = -rj * ft;
      }
    } else if constexpr (Rolling::active) {
      const double m = rolling.torque(wi - wj, fn, r_eff, dt, tally.dissipated_rolling, *roll);
      ti += m;
      tj -= m;
    }
  }

  /// Energy lost in the half step after a contact opened: its last dashpot forces `dashpot`
  /// times the drift (relative normal and tangential velocities vn, vt, m/s); zeroes them.
  void opened(double vn, double vt, double dt, double* dashpot, Tally& tally) const {
    tally.dissipated_normal += 0.5 * dashpot[0] * vn * dt;
    tally.dissipated_tangential += 0.5 * dashpot[1] * vt * dt;
    dashpot[0] = dashpot[1] = 0.0;
  }

  /// Energy the last rolling torque `roll` took in the half step after the contact opened
  /// (relative rate w_rel, rad/s); zeroes it.
  void opened_rolling(double w_rel, double dt, double& roll, Tally& tally) const {
    if constexpr (Rolling::active) {
      Rolling::opened(w_rel, dt, roll, tally.dissipated_rolling);
    }
  }

  /// Energy lost when a contact with tangential displacement `shear` opens.
  double released(double shear) const {
    if constexpr (Tangential::active) {
      return 0.5 * tangential.kt * shear * shear;
    } else {
      return 0.0;
    }
  }
};

template <class L> L make_law(const ContactLaw& c) {
  return L{decltype(L::normal)::from(c), decltype(L::damping)::from(c),
           decltype(L::tangential)::from(c), decltype(L::rolling)::from(c)};
}

} // namespace dem::contact
