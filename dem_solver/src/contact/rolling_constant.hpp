#pragma once
// rolling = "constant": a torque mu_roll R_eff |F_n| against the relative rolling rate
// (the simplest rolling resistance; it chatters around zero rate, so it suits dense, slow
// packings, not rolling-speed studies). rolling = "none": nothing.

#include <cmath>

namespace dem::contact {

struct RollingNone {
  static constexpr bool active = false;
};

struct RollingConstant {
  static constexpr bool active = true;
  double mu_roll;

  /// Torque on i (N m); j gets the opposite.
  double torque(double w_rel, double fn, double r_eff, double dt, double& dissipated) const {
    if (w_rel == 0.0)
      return 0.0;
    const double m = -std::copysign(mu_roll * r_eff * std::abs(fn), w_rel);
    dissipated += -m * w_rel * dt;
    return m;
  }
};

} // namespace dem::contact
