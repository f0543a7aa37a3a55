#pragma once
// normal = "hooke": F = kn delta (linear spring).

namespace dem::contact {

struct NormalHooke {
  double kn; // N/m

  /// Elastic force (N); `stiffness` (N/m) for the damping model, `energy` stored (J).
  double force(double delta, double /*r_eff*/, double& stiffness, double& energy) const {
    stiffness = kn;
    energy = 0.5 * kn * delta * delta;
    return kn * delta;
  }
};

} // namespace dem::contact
