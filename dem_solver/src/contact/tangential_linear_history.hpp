#pragma once
// tangential = "linear_history": spring kt on the accumulated tangential displacement, dashpot
// gamma_t, Coulomb slider mu |F_n| (the paper's). In 2-D the displacement is a scalar along
// t = (-n_y, n_x); keeping it as a scalar is LAMMPS' rotate-and-rescale of the shear vector.
// tangential = "none": no tangential force and no history.

#include <cmath>

namespace dem::contact {

struct TangentialNone {
  static constexpr bool active = false;
  double kt = 0.0;
};

struct TangentialLinearHistory {
  static constexpr bool active = true;
  double kt;      // N/m
  double gamma_t; // 1/s
  double mu;

  /// Tangential force on i (N) along t; updates `shear` (m); adds the energy figures.
  double force(double vt, double fn, double m_eff, double dt, double& shear, double& elastic,
               double& dissipated) const {
    const double s_trial = shear + vt * dt;
    const double ct = gamma_t * m_eff;
    double ft = -kt * s_trial - ct * vt;
    const double fmax = mu * std::abs(fn);
    // The spring's energy is a state function (0.5 kt s^2), so only the dashpot and the
    // slider's slip are counted as dissipated; charging -ft vt dt instead would add a
    // spurious 0.5 kt (vt dt)^2 every step of a sticking contact.
    double lost = ct * vt * vt * dt;
    double s = s_trial;
    if (std::abs(ft) > fmax) {
      ft = std::copysign(fmax, ft);
      s = -(ft + ct * vt) / kt; // the spring keeps what the slider lets through
      lost += fmax * std::abs(s_trial - s);
    }
    shear = s;
    dissipated += lost;
    elastic += 0.5 * kt * s * s;
    return ft;
  }
};

} // namespace dem::contact
