#pragma once
// damping = "none" | "gamma" | "restitution": the dashpot coefficient c (kg/s) of the normal
// force F_n = F_elastic - c v_n. (The parts of a sub-model struct: normal.hpp.)

#include "dem/contact_law.hpp"

#include <cmath>

namespace dem::contact {

struct DampingNone {
  static constexpr bool active = false;
  static DampingNone from(const ContactLaw&) { return {}; }
  static void validate(const ContactLaw&) {}
  double coefficient(double, double) const { return 0.0; }
  static double reference_coefficient(const ContactLaw&, double, double) { return 0.0; }
  static double damping_ratio(const ContactLaw&, double) { return 0.0; }
};

/// c = m_eff gamma_n (LAMMPS gran/hooke's gamma_n).
struct DampingGamma {
  static constexpr bool active = true;
  double gamma_n; // 1/s

  static DampingGamma from(const ContactLaw& c) { return {c.gamma_n}; }
  static void validate(const ContactLaw& c) {
    require_parameter(c.gamma_n >= 0.0, "gamma_n", c.gamma_n, "must be >= 0");
  }
  double coefficient(double m_eff, double /*stiffness*/) const { return gamma_n * m_eff; }
  static double reference_coefficient(const ContactLaw& c, double m_eff, double) {
    return c.gamma_n * m_eff;
  }
  /// zeta of the stiffest contact, whose undamped angular frequency is w_n (rad/s).
  static double damping_ratio(const ContactLaw& c, double w_n) { return c.gamma_n / (2.0 * w_n); }
};

/// c = f sqrt(m_eff S): for Hooke f = 2 zeta gives the restitution exactly; for Hertz it is
/// Tsuji's form with S the tangent stiffness.
struct DampingRestitution {
  static constexpr bool active = true;
  double factor;

  static DampingRestitution from(const ContactLaw& c) { return {c.restitution_factor()}; }
  static void validate(const ContactLaw& c) {
    require_parameter(c.restitution > 0.0 && c.restitution <= 1.0, "restitution", c.restitution,
                      "must be in (0, 1]");
  }
  /// Restitution 1 is no dashpot: the kernels then run DampingNone's.
  static bool idle(const ContactLaw& c) { return c.restitution >= 1.0; }
  double coefficient(double m_eff, double stiffness) const {
    return factor * std::sqrt(m_eff * stiffness);
  }
  static double reference_coefficient(const ContactLaw& c, double m_eff, double stiffness) {
    return c.restitution_factor() * std::sqrt(m_eff * stiffness);
  }
  static double damping_ratio(const ContactLaw& c, double) { return 0.5 * c.restitution_factor(); }
};

} // namespace dem::contact
