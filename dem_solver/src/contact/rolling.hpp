#pragma once
// rolling = "none" | "constant". (The parts of a sub-model struct: normal.hpp.)

#include "dem/contact_law.hpp"

#include <cmath>

namespace dem::contact {

struct RollingNone {
  static constexpr bool active = false;
  static RollingNone from(const ContactLaw&) { return {}; }
  static void validate(const ContactLaw&) {}
  static double reference_torque(const ContactLaw&, double, double, double) { return 0.0; }
};

/// A torque mu_roll R_eff |F_n| against the relative rolling rate (the simplest rolling
/// resistance; it chatters around zero rate, so it suits dense, slow packings, not
/// rolling-speed studies).
struct RollingConstant {
  static constexpr bool active = true;
  double mu_roll;

  static RollingConstant from(const ContactLaw& c) { return {c.mu_roll}; }
  static void validate(const ContactLaw& c) {
    require_parameter(c.mu_roll >= 0.0, "mu_roll", c.mu_roll, "must be >= 0");
  }

  /// Torque on i (N m); j gets the opposite.
  double torque(double w_rel, double fn, double r_eff, double dt, double& dissipated) const {
    if (w_rel == 0.0) {
      return 0.0;
    }
    const double m = -std::copysign(mu_roll * r_eff * std::abs(fn), w_rel);
    dissipated += -m * w_rel * dt;
    return m;
  }
  static double reference_torque(const ContactLaw& c, double w_rel, double fn, double r_eff) {
    return w_rel == 0.0 ? 0.0 : -std::copysign(c.mu_roll * r_eff * std::abs(fn), w_rel);
  }
};

} // namespace dem::contact
