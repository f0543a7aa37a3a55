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

  /// Torque on i (N m); j gets the opposite. `last` holds the torque of the contact's last
  /// evaluation (N m, 0 when it was not in contact) and is updated. Velocity Verlet applies the
  /// mean of the two torques over the drift, so the energy they take is (M_last + M) / 2 times
  /// the relative rotation w_rel dt. At rest in a packing the torque flips with w_rel every step
  /// and that mean is about zero; booking -M w_rel dt instead charged |M w_rel| dt each step
  /// (case B: 8x the initial energy, a ledger balance of 0.86).
  double torque(double w_rel, double fn, double r_eff, double dt, double& dissipated,
                double& last) const {
    const double m = w_rel == 0.0 ? 0.0 : -std::copysign(mu_roll * r_eff * std::abs(fn), w_rel);
    dissipated += -0.5 * (last + m) * w_rel * dt;
    last = m;
    return m;
  }
  /// The energy the last torque `last` took in the half step after the contact opened (relative
  /// rate w_rel, rad/s); zeroes it.
  static void opened(double w_rel, double dt, double& last, double& dissipated) {
    dissipated += -0.5 * last * w_rel * dt;
    last = 0.0;
  }
  static double reference_torque(const ContactLaw& c, double w_rel, double fn, double r_eff) {
    return w_rel == 0.0 ? 0.0 : -std::copysign(c.mu_roll * r_eff * std::abs(fn), w_rel);
  }
};

} // namespace dem::contact
