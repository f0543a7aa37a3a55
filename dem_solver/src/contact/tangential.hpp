#pragma once
// tangential = "none" | "linear_history". (The parts of a sub-model struct: normal.hpp.)

#include "dem/contact_law.hpp"

#include <cmath>
#include <limits>

namespace dem::contact {

/// No tangential force and no history.
struct TangentialNone {
  static constexpr bool active = false;
  double kt = 0.0;
  static TangentialNone from(const ContactLaw&) { return {}; }
  static void validate(const ContactLaw&) {}
  static double reference_force(const ContactLaw&, double, double, double, double) { return 0.0; }
  static double critical_time_step(const ContactLaw&, double, double) {
    return std::numeric_limits<double>::infinity();
  }
  static double linear_stiffness(const ContactLaw&) { return 0.0; }
};

/// Spring kt on the accumulated tangential displacement, dashpot gamma_t, Coulomb slider
/// mu |F_n| (the paper's). In 2-D the displacement is a scalar along t = (-n_y, n_x); keeping
/// it as a scalar is LAMMPS' rotate-and-rescale of the shear vector.
struct TangentialLinearHistory {
  static constexpr bool active = true;
  double kt;      // N/m
  double gamma_t; // 1/s
  double mu;

  static TangentialLinearHistory from(const ContactLaw& c) { return {c.kt, c.gamma_t, c.mu}; }
  static void validate(const ContactLaw& c) {
    require_parameter(c.kt > 0.0, "kt", c.kt, "must be positive");
    require_parameter(c.gamma_t >= 0.0, "gamma_t", c.gamma_t, "must be >= 0");
    require_parameter(c.mu >= 0.0, "mu", c.mu, "must be >= 0");
  }
  /// The plain form: the force on i along t for the displacement `shear` (m) as it stands.
  static double reference_force(const ContactLaw& c, double shear, double vt, double fn,
                                double m_eff) {
    const double ft = -c.kt * shear - c.gamma_t * m_eff * vt;
    return std::abs(ft) > c.mu * std::abs(fn) ? std::copysign(c.mu * std::abs(fn), ft) : ft;
  }
  /// s, the central-difference limit of the tangential mode (effective masses m_n normal,
  /// m_t tangential with rotation).
  static double critical_time_step(const ContactLaw& c, double m_n, double m_t) {
    const double w_t = std::sqrt(c.kt / m_t);
    const double zeta_t = c.gamma_t * m_n / (2.0 * std::sqrt(c.kt * m_t));
    return 2.0 / w_t * (std::sqrt(1.0 + zeta_t * zeta_t) - zeta_t);
  }
  static double linear_stiffness(const ContactLaw& c) { return c.kt; }

  /// Tangential force on i (N) along t; updates `shear` (m); adds the energy figures.
  /// `dashpot`, if given, holds the dashpot force ct vt (N) of the contact's last evaluation
  /// and is updated: the dissipation is then exact for velocity Verlet (see below).
  double force(double vt, double fn, double m_eff, double dt, double& shear, double& elastic,
               double& dissipated, double* dashpot = nullptr) const {
    const double s_trial = shear + vt * dt;
    const double ct = gamma_t * m_eff;
    double ft = -kt * s_trial - ct * vt;
    const double fmax = mu * std::abs(fn);
    // Energy into the contact over the drift that took the contact points apart by vt dt is,
    // for velocity Verlet, the mean of this and the last evaluation's force times vt dt. The
    // spring's share is exactly its energy change 0.5 kt s^2 (a state function); the dashpot's
    // is dissipated. Without the last force, c vt^2 dt overcounts by c dt (delta vt)^2 / 4.
    const double fd = ct * vt;
    double lost = dashpot ? 0.5 * (*dashpot + fd) * vt * dt : fd * vt * dt;
    if (dashpot) {
      *dashpot = fd;
    }
    double s = s_trial;
    if (std::abs(ft) > fmax) {
      ft = std::copysign(fmax, ft);
      s = -(ft + ct * vt) / kt; // the spring keeps what the slider lets through
      // The slider passes the spring's force, whose mean over the step is kt (s_old + s) / 2,
      // through the slip s_trial - s: that product is the spring energy not stored.
      lost += 0.5 * kt * (shear + s) * (s_trial - s);
    }
    shear = s;
    dissipated += lost;
    elastic += 0.5 * kt * s * s;
    return ft;
  }
};

} // namespace dem::contact
