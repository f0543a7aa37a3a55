// The compiled force kernels: one per combination of sub-models, periodicity and threading,
// picked once in System::setup so the inner loop never tests a model flag.
//
// One thread: a half-list scatter (f_i += F, f_j -= F). Several threads: each entry's force
// goes to a buffer, then every particle gathers its contributions in exactly the order the
// scatter adds them, so the result is bitwise the same for any thread count.

#include "contact/law.hpp"
#include "dem/polygon_contact.hpp"
#include "dem/system.hpp"

#include <cmath>

namespace dem {

using contact::Tally;

template <class L, bool Periodic, bool Parallel> struct ForceKernel {
  static void run(System& s) {
    Particles& p = s.p_;
    NeighborList& nl = s.nl_;
    const L law = contact::make_law<L>(s.law_);
    const std::size_t n = p.size();
    const double dt = s.force_dt_;
    const double gx = s.settings_.gravity_x, gy = s.settings_.gravity_y;
    const double* __restrict x = p.x.data();
    const double* __restrict y = p.y.data();
    const double* __restrict vx = p.vx.data();
    const double* __restrict vy = p.vy.data();
    const double* __restrict w = p.omega.data();
    const double* __restrict rad = p.radius.data();
    const double* __restrict inv_m = p.inv_mass.data();
    const double* __restrict mass = p.mass.data();
    double* __restrict fx = p.fx.data();
    double* __restrict fy = p.fy.data();
    double* __restrict tq = p.torque.data();
    const double* fxe = p.fx_ext.empty() ? nullptr : p.fx_ext.data();
    const double* fye = p.fy_ext.empty() ? nullptr : p.fy_ext.data();
    const std::uint32_t* __restrict off = nl.offset.data();
    const std::uint32_t* __restrict other = nl.other.data();
    const std::uint8_t* __restrict image = nl.image.data();
    double* __restrict shear = nl.shear.data();
    const double* __restrict meff = nl.m_eff.data();
    double sx[9], sy[9];
    for (std::uint8_t c = 0; c < 9; ++c) {
      sx[c] = nl.shift_x(c);
      sy[c] = nl.shift_y(c);
    }

    // The pair force of entry e of particle i, or false when the pair is apart.
    auto pair = [&](std::size_t i, std::uint32_t e, double xi, double yi, double ri, double vxi,
                    double vyi, double wi, double imi, double& cfx, double& cfy, double& cti,
                    double& ctj, Tally& tally) {
      const std::uint32_t j = other[e];
      double dx = xi - x[j], dy = yi - y[j];
      if constexpr (Periodic) {
        dx -= sx[image[e]];
        dy -= sy[image[e]];
      }
      const double rj = rad[j];
      const double rsum = ri + rj;
      const double r2 = dx * dx + dy * dy;
      if (r2 >= rsum * rsum) {
        if constexpr (L::tangential_type::active) {
          tally.dissipated_tangential += law.released(shear[e]);
          shear[e] = 0.0;
        }
        return false;
      }
      (void)i;
      (void)imi;
      const double r = std::sqrt(r2);
      const double inv_r = 1.0 / r;
      const double nx = dx * inv_r, ny = dy * inv_r;
      const double m_eff = meff[e];
      const double r_eff = ri * rj / rsum;
      law.evaluate(nx, ny, rsum - r, r_eff, m_eff, ri, rj, vxi - vx[j], vyi - vy[j], wi, w[j], dt,
                   shear[e], cfx, cfy, cti, ctj, tally);
      return true;
    };

    double en = 0, et = 0, dn = 0, dtg = 0, dr = 0;
    if constexpr (!Parallel) {
      Tally tally;
      for (std::size_t i = 0; i < n; ++i) {
        fx[i] = mass[i] * gx;
        fy[i] = mass[i] * gy;
        tq[i] = 0.0;
      }
      if (fxe)
        for (std::size_t i = 0; i < n; ++i) {
          fx[i] += fxe[i];
          fy[i] += fye[i];
        }
      for (std::size_t i = 0; i < n; ++i) {
        const double xi = x[i], yi = y[i], ri = rad[i], vxi = vx[i], vyi = vy[i], wi = w[i],
                     imi = inv_m[i];
        double fxi = 0.0, fyi = 0.0, ti = 0.0;
        for (std::uint32_t e = off[i]; e < off[i + 1]; ++e) {
          double cfx, cfy, cti, ctj;
          if (!pair(i, e, xi, yi, ri, vxi, vyi, wi, imi, cfx, cfy, cti, ctj, tally))
            continue;
          const std::uint32_t j = other[e];
          fxi += cfx;
          fyi += cfy;
          ti += cti;
          fx[j] -= cfx;
          fy[j] -= cfy;
          tq[j] += ctj;
        }
        fx[i] += fxi;
        fy[i] += fyi;
        tq[i] += ti;
      }
      en = tally.elastic_normal;
      et = tally.elastic_tangential;
      dn = tally.dissipated_normal;
      dtg = tally.dissipated_tangential;
      dr = tally.dissipated_rolling;
    } else {
      double* __restrict pfx = s.pair_fx_.data();
      double* __restrict pfy = s.pair_fy_.data();
      double* __restrict pti = s.pair_ti_.data();
      double* __restrict ptj = s.pair_tj_.data();
      const std::uint32_t* __restrict goff = nl.gather_offset.data();
      const std::uint32_t* __restrict gsplit = nl.gather_split.data();
      const std::uint32_t* __restrict gath = nl.gather.data();
      const long nn = static_cast<long>(n);
#pragma omp parallel num_threads(s.threads_) reduction(+ : en, et, dn, dtg, dr)
      {
        Tally tally;
#pragma omp for schedule(static)
        for (long li = 0; li < nn; ++li) {
          const std::size_t i = static_cast<std::size_t>(li);
          const double xi = x[i], yi = y[i], ri = rad[i], vxi = vx[i], vyi = vy[i], wi = w[i],
                       imi = inv_m[i];
          for (std::uint32_t e = off[i]; e < off[i + 1]; ++e) {
            double cfx, cfy, cti, ctj;
            if (!pair(i, e, xi, yi, ri, vxi, vyi, wi, imi, cfx, cfy, cti, ctj, tally))
              cfx = cfy = cti = ctj = 0.0;
            pfx[e] = cfx;
            pfy[e] = cfy;
            pti[e] = cti;
            ptj[e] = ctj;
          }
        }
#pragma omp for schedule(static)
        for (long li = 0; li < nn; ++li) {
          const std::size_t i = static_cast<std::size_t>(li);
          double gfx = mass[i] * gx, gfy = mass[i] * gy, gt = 0.0;
          if (fxe) { // the same sum as the serial path's
            gfx += fxe[i];
            gfy += fye[i];
          }
          std::uint32_t k = goff[i];
          for (; k < gsplit[i]; ++k) {
            const std::uint32_t e = gath[k];
            gfx -= pfx[e];
            gfy -= pfy[e];
            gt += ptj[e];
          }
          double fxi = 0.0, fyi = 0.0, ti = 0.0;
          for (std::uint32_t e = off[i]; e < off[i + 1]; ++e) {
            fxi += pfx[e];
            fyi += pfy[e];
            ti += pti[e];
          }
          gfx += fxi;
          gfy += fyi;
          gt += ti;
          for (; k < goff[i + 1]; ++k) {
            const std::uint32_t e = gath[k];
            gfx -= pfx[e];
            gfy -= pfy[e];
            gt += ptj[e];
          }
          fx[i] = gfx;
          fy[i] = gfy;
          tq[i] = gt;
        }
        en += tally.elastic_normal;
        et += tally.elastic_tangential;
        dn += tally.dissipated_normal;
        dtg += tally.dissipated_tangential;
        dr += tally.dissipated_rolling;
      }
    }

    // Walls: few entries, one thread, the same order for any thread count.
    Tally wt;
    for (std::size_t k = 0; k < nl.wall_particle.size(); ++k) {
      const std::uint32_t i = nl.wall_particle[k];
      double d, nx, ny;
      s.walls_[nl.wall_index[k]].closest(x[i], y[i], d, nx, ny);
      const double ri = rad[i];
      if (d >= ri) {
        wt.dissipated_tangential += law.released(nl.wall_shear[k]);
        nl.wall_shear[k] = 0.0;
        continue;
      }
      double cfx, cfy, cti, ctj;
      law.evaluate(nx, ny, ri - d, ri, mass[i], ri, 0.0, vx[i], vy[i], w[i], 0.0, dt,
                   nl.wall_shear[k], cfx, cfy, cti, ctj, wt);
      fx[i] += cfx;
      fy[i] += cfy;
      tq[i] += cti;
    }

    EnergyLedger& led = s.ledger_;
    led.elastic_normal = en + wt.elastic_normal;
    led.elastic_tangential = et + wt.elastic_tangential;
    led.dissipated_normal += dn + wt.dissipated_normal;
    led.dissipated_tangential += dtg + wt.dissipated_tangential;
    led.dissipated_rolling += dr + wt.dissipated_rolling;
  }
};

namespace {

using KernelFn = void (*)(System&);

template <class N, class D, class T, class R> KernelFn pick(bool periodic, bool parallel) {
  using L = contact::Law<N, D, T, R>;
  if (periodic)
    return parallel ? &ForceKernel<L, true, true>::run : &ForceKernel<L, true, false>::run;
  return parallel ? &ForceKernel<L, false, true>::run : &ForceKernel<L, false, false>::run;
}

template <class N, class D, class T>
KernelFn pick(const ContactLaw& c, bool periodic, bool parallel) {
  if (c.rolling == RollingModel::Constant)
    return pick<N, D, T, contact::RollingConstant>(periodic, parallel);
  return pick<N, D, T, contact::RollingNone>(periodic, parallel);
}

template <class N, class D> KernelFn pick(const ContactLaw& c, bool periodic, bool parallel) {
  if (c.tangential == TangentialModel::LinearHistory)
    return pick<N, D, contact::TangentialLinearHistory>(c, periodic, parallel);
  return pick<N, D, contact::TangentialNone>(c, periodic, parallel);
}

template <class N> KernelFn pick(const ContactLaw& c, bool periodic, bool parallel) {
  switch (c.damping) {
  case DampingModel::Gamma:
    return pick<N, contact::DampingGamma>(c, periodic, parallel);
  case DampingModel::Restitution:
    return c.restitution < 1.0 ? pick<N, contact::DampingRestitution>(c, periodic, parallel)
                               : pick<N, contact::DampingNone>(c, periodic, parallel);
  default:
    return pick<N, contact::DampingNone>(c, periodic, parallel);
  }
}

} // namespace

void System::choose_kernel() {
  const bool periodic = domain_.periodic_x || domain_.periodic_y;
  const bool parallel = threads_ > 1;
  if (p_.has_polygons()) { // only then: disc scenes keep their kernels as they were
    kernel_ = polygon_kernel(*this, periodic);
    return;
  }
  kernel_ = law_.normal == NormalModel::Hertz
                ? pick<contact::NormalHertz>(law_, periodic, parallel)
                : pick<contact::NormalHooke>(law_, periodic, parallel);
}

} // namespace dem
