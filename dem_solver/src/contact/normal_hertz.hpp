#pragma once
// normal = "hertz": F = (4/3) E* sqrt(R*) delta^(3/2), tangent stiffness 2 E* sqrt(R* delta).

#include <cmath>

namespace dem::contact {

struct NormalHertz {
  double coefficient; // Pa, (4/3) E*

  double force(double delta, double r_eff, double& stiffness, double& energy) const {
    const double root = std::sqrt(r_eff * delta);
    const double f = coefficient * root * delta;
    stiffness = 1.5 * coefficient * root;
    energy = 0.4 * f * delta; // integral of F d(delta) = (2/5) F delta
    return f;
  }
};

} // namespace dem::contact
