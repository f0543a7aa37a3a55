#pragma once
// The kick + drift of one particle (the integration pass of system.cpp): the arithmetic every
// path that integrates a particle shares, so they give bitwise the same trajectory.

#include "dem/system.hpp"

#include <algorithm>
#include <cmath>

namespace dem::kick {

struct Arrays {
  double *x, *y, *vx, *vy, *th, *w;
  const double *fx, *fy, *tq, *im, *ii, *m, *xr, *yr;
  System::Body* body; // the disc kernels' copy (see System::Body)
};

/// Per-block sums of the integration: J, J, m^2 (largest squared displacement since the build).
struct Sums {
  double work = 0.0, local = 0.0, disp2 = 0.0;
};

// Cundall: each force component loses alpha |F| against the velocity's sign.
inline double cundall(double alpha, double f, double v) {
  return -alpha * std::abs(f) * ((v > 0) - (v < 0));
}

/// J, the local damping's share of the kinetic energy change in one half kick of h = dt/2 of
/// one degree of freedom (inverse mass im, force f, damping force df, velocity v before it).
/// The kick changes the energy by h (f + df) (v + u) / 2 exactly (u after it); the ledger
/// charges the other forces the trapezoid rule over the drift plus Verlet's bounded term
/// h^2 im f^2 / 2 at each end, which leaves the damping h df v + h^2 im (df^2 / 2 + f df) in a
/// step's second kick and h df v + h^2 im df^2 / 2 in its first. Charging h df (v + u) / 2 in
/// both instead books h^2 im f (df' - df) / 2 too much each time the velocity changes sign
/// between the two kicks around a force evaluation (df' and df of opposite signs): that is
/// every step where a chattering torque (constant rolling resistance) keeps a grain at rest,
/// and it was 24 J of case B's 25 J of local damping.
template <bool SecondKick>
[[gnu::always_inline]] inline double local_share(double h, double im, double f, double df,
                                                 double v) {
  return h * df * v + h * h * im * df * (0.5 * df + (SecondKick ? f : 0.0));
}

/// The velocity half kick(s) of one particle (two when Fused: the previous step's second and
/// this step's first), with the local damping force and its dissipated work when Local.
template <bool Fused, bool Local>
[[gnu::always_inline]] inline void half_kicks(double& vxi, double& vyi, double& wi, double fxi,
                                              double fyi, double tqi, double imi, double iii,
                                              double h, double alpha, Sums& s) {
  const int kicks = Fused ? 2 : 1;
  for (int k = 0; k < kicks; ++k) {
    if constexpr (Local) {
      const double dfx = cundall(alpha, fxi, vxi), dfy = cundall(alpha, fyi, vyi),
                   dtq = cundall(alpha, tqi, wi);
      const double ux = vxi + h * (fxi + dfx) * imi, uy = vyi + h * (fyi + dfy) * imi,
                   uw = wi + h * (tqi + dtq) * iii;
      // Fused: the first is the previous step's second kick.
      if (Fused && k == 0) {
        s.local -= local_share<true>(h, imi, fxi, dfx, vxi) +
                   local_share<true>(h, imi, fyi, dfy, vyi) +
                   local_share<true>(h, iii, tqi, dtq, wi);
      } else {
        s.local -= local_share<false>(h, imi, fxi, dfx, vxi) +
                   local_share<false>(h, imi, fyi, dfy, vyi) +
                   local_share<false>(h, iii, tqi, dtq, wi);
      }
      vxi = ux;
      vyi = uy;
      wi = uw;
    } else {
      vxi += h * fxi * imi;
      vyi += h * fyi * imi;
      wi += h * tqi * iii;
    }
  }
}

/// [the previous step's second half kick, when Fused] + this step's first half kick + drift of
/// particle i, with h = dt / 2. The fused kick repeats the separate kick's arithmetic, so fusing
/// is bitwise neutral.
template <bool Fused, bool Local, bool Bodies>
[[gnu::always_inline]] inline void one(const Arrays& a, long i, double dt, double h, double gx,
                                       double gy, double alpha, Sums& s) {
  double vxi = a.vx[i], vyi = a.vy[i], wi = a.w[i];
  const double fxi = a.fx[i], fyi = a.fy[i], tqi = a.tq[i], imi = a.im[i], iii = a.ii[i];
  half_kicks<Fused, Local>(vxi, vyi, wi, fxi, fyi, tqi, imi, iii, h, alpha, s);
  a.vx[i] = vxi;
  a.vy[i] = vyi;
  a.w[i] = wi;
  const double dx = dt * vxi, dy = dt * vyi;
  const double xi = a.x[i] + dx, yi = a.y[i] + dy;
  a.x[i] = xi;
  a.y[i] = yi;
  a.th[i] += dt * wi;
  const double mi = a.m[i];
  // Fixed particles (inv_mass 0) do not move, so they add no work either.
  s.work += (imi > 0.0 ? mi : 0.0) * (gx * dx + gy * dy);
  const double ex = xi - a.xr[i], ey = yi - a.yr[i];
  s.disp2 = std::max(s.disp2, ex * ex + ey * ey);
  if constexpr (Bodies) {
    // Everything but the radius, which only a build or refresh() changes.
    System::Body& bd = a.body[i];
    bd.x = xi;
    bd.y = yi;
    bd.vx = vxi;
    bd.vy = vyi;
    bd.w = wi;
    bd.im = imi;
    bd.m = mi;
  }
}

/// The same kick + drift with the state in the Body record alone (System's lazy mode, where
/// the record is ahead of Particles and System::sync_particles() copies it back before
/// anything else reads Particles): one line per particle instead of seven arrays. Bitwise the
/// arithmetic of one().
template <bool Fused, bool Local>
[[gnu::always_inline]] inline void one_body(const Arrays& a, long i, double dt, double h, double gx,
                                            double gy, double alpha, Sums& s) {
  System::Body& bd = a.body[i];
  double vxi = bd.vx, vyi = bd.vy, wi = bd.w;
  const double fxi = a.fx[i], fyi = a.fy[i], tqi = a.tq[i], imi = bd.im, iii = a.ii[i];
  half_kicks<Fused, Local>(vxi, vyi, wi, fxi, fyi, tqi, imi, iii, h, alpha, s);
  const double dx = dt * vxi, dy = dt * vyi;
  const double xi = bd.x + dx, yi = bd.y + dy;
  bd.x = xi;
  bd.y = yi;
  bd.vx = vxi;
  bd.vy = vyi;
  bd.w = wi;
  a.th[i] += dt * wi;
  s.work += (imi > 0.0 ? bd.m : 0.0) * (gx * dx + gy * dy);
  const double ex = xi - a.xr[i], ey = yi - a.yr[i];
  s.disp2 = std::max(s.disp2, ex * ex + ey * ey);
}

} // namespace dem::kick
