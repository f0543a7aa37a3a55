#pragma once
// damping = "none" | "gamma" | "restitution": the dashpot coefficient c (kg/s) of the normal
// force F_n = F_elastic - c v_n.

#include <cmath>

namespace dem::contact {

struct DampingNone {
  static constexpr bool active = false;
  double coefficient(double, double) const { return 0.0; }
};

/// c = m_eff gamma_n (LAMMPS gran/hooke's gamma_n).
struct DampingGamma {
  static constexpr bool active = true;
  double gamma_n; // 1/s
  double coefficient(double m_eff, double /*stiffness*/) const { return gamma_n * m_eff; }
};

/// c = f sqrt(m_eff S): for Hooke f = 2 zeta gives the restitution exactly; for Hertz it is
/// Tsuji's form with S the tangent stiffness.
struct DampingRestitution {
  static constexpr bool active = true;
  double factor;
  double coefficient(double m_eff, double stiffness) const {
    return factor * std::sqrt(m_eff * stiffness);
  }
};

} // namespace dem::contact
