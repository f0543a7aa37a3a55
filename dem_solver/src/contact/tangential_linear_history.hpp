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
    const double s_old = shear;
    double s = s_old + vt * dt;
    const double ct = gamma_t * m_eff;
    double ft = -kt * s - ct * vt;
    const double fmax = mu * std::abs(fn);
    if (std::abs(ft) > fmax) {
      ft = std::copysign(fmax, ft);
      s = -(ft + ct * vt) / kt; // the spring keeps what the slider lets through
    }
    shear = s;
    const double e_new = 0.5 * kt * s * s;
    // Work the tangential force did on the pair, less what the spring stored: the slider and
    // the dashpot took the rest.
    dissipated += -ft * vt * dt - (e_new - 0.5 * kt * s_old * s_old);
    elastic += e_new;
    return ft;
  }
};

} // namespace dem::contact
