#pragma once
// normal = "hooke" | "hertz": the elastic normal force of an overlap delta (m).
//
// Every sub-model struct of every kind (normal.hpp, damping.hpp, tangential.hpp, rolling.hpp)
// has the same parts, so the catalogue (catalogue.hpp) can build kernels, the plain reference,
// the time step and the checks from the list in dem/contact_law.hpp alone:
//   from(ContactLaw)   the kernel's parameters        validate(ContactLaw)  throws naming a key
//   the kernel's member functions                     reference_*           the plain form
//   the stability figures the time step needs (critical_stiffness, damping_ratio, ...).

#include "dem/contact_law.hpp"

#include <cmath>

namespace dem::contact {

/// F = kn delta (linear spring).
struct NormalHooke {
  double kn; // N/m

  static NormalHooke from(const ContactLaw& c) { return {c.kn}; }
  static void validate(const ContactLaw& c) {
    require_parameter(c.kn > 0.0 && std::isfinite(c.kn), "kn", c.kn, "must be positive");
  }

  /// Elastic force (N); `stiffness` (N/m) for the damping model, `energy` stored (J).
  double force(double delta, double /*r_eff*/, double& stiffness, double& energy) const {
    stiffness = kn;
    energy = 0.5 * kn * delta * delta;
    return kn * delta;
  }

  static double reference_force(const ContactLaw& c, double delta, double, double& stiffness) {
    stiffness = c.kn;
    return c.kn * delta;
  }
  /// N/m, the stiffest contact the time step must resolve (grains of mass m_n, radius r_max,
  /// closing at the case's reference velocity v).
  static double critical_stiffness(const ContactLaw& c, double, double, double) { return c.kn; }
  /// N/m, the linear stiffness a bond acts in parallel with (0: none that is linear).
  static double linear_stiffness(const ContactLaw& c) { return c.kn; }
};

/// F = (4/3) E* sqrt(R*) delta^(3/2), tangent stiffness 2 E* sqrt(R* delta).
struct NormalHertz {
  double coefficient; // Pa, (4/3) E*

  static NormalHertz from(const ContactLaw& c) { return {4.0 / 3.0 * c.hertz_effective_modulus()}; }
  static void validate(const ContactLaw& c) {
    require_parameter(c.youngs_modulus > 0.0, "youngs_modulus", c.youngs_modulus,
                      "must be positive");
    require_parameter(c.poisson_ratio > -1.0 && c.poisson_ratio < 0.5, "poisson_ratio",
                      c.poisson_ratio, "must be in (-1, 0.5)");
  }

  double force(double delta, double r_eff, double& stiffness, double& energy) const {
    const double root = std::sqrt(r_eff * delta);
    const double f = coefficient * root * delta;
    stiffness = 1.5 * coefficient * root;
    energy = 0.4 * f * delta; // integral of F d(delta) = (2/5) F delta
    return f;
  }

  static double reference_force(const ContactLaw& c, double delta, double r_eff,
                                double& stiffness) {
    const double e_star = c.hertz_effective_modulus();
    stiffness = 2.0 * e_star * std::sqrt(r_eff * delta);
    return 4.0 / 3.0 * e_star * std::sqrt(r_eff) * std::pow(delta, 1.5);
  }
  /// The tangent stiffness at the largest overlap of a head-on impact at speed v between two
  /// grains of radius r_max (effective radius r_max / 2, effective mass m_n).
  static double critical_stiffness(const ContactLaw& c, double m_n, double r_max, double v) {
    const double e_star = c.hertz_effective_modulus(), r_eff = 0.5 * r_max;
    const double delta = std::pow(15.0 * m_n * v * v / (16.0 * e_star * std::sqrt(r_eff)), 0.4);
    return 2.0 * e_star * std::sqrt(r_eff * delta);
  }
  static double linear_stiffness(const ContactLaw&) { return 0.0; }
};

} // namespace dem::contact
