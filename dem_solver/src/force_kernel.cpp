// The compiled force kernels: one per combination of sub-models and periodicity, picked once
// in System::setup so the inner loop never tests a model flag.
//
// Storage (cell-sorted) is cut into a fixed number of contiguous blocks that depends on N only.
// Each block scatters its half-list forces (f_i += F, f_j -= F) straight into its own
// particles; a contribution to a particle of another block (the pairs across a block border
// and across a periodic seam: a few % of them) goes to a small per-(source, target) buffer,
// added after a barrier in block order. The summation order is therefore the same for any
// thread count: the trajectory is bitwise independent of it, with no atomics and no
// per-entry force buffers. run() is called by every thread of a team (the step's one
// parallel region) or by one thread outside any region: its loops are orphaned `omp for`s.

#include "contact/law.hpp"
#include "dem/polygon_contact.hpp"
#include "dem/system.hpp"

#include <algorithm>
#include <cmath>

namespace dem {

using contact::Tally;

namespace {

std::size_t block_of(const std::vector<std::uint32_t>& start, std::uint32_t j) {
  return static_cast<std::size_t>(std::upper_bound(start.begin(), start.end(), j) - start.begin()) -
         1;
}

} // namespace

template <class L, bool Periodic, bool Team> struct ForceKernel {
  static_assert(Team, "the disc kernels are team kernels; polygon_contact.cpp has its own");

  static void run(System& s) {
    // One branch per step; inside, the dashpot booking is compiled in or out.
    if (L::has_dashpot && s.keep_dashpot_) {
      body<L::has_dashpot>(s);
    } else {
      body<false>(s);
    }
  }

  template <bool Dash> static void body(System& s) {
    Particles& p = s.p_;
    NeighborList& nl = s.nl_;
    const L law = contact::make_law<L>(s.law_);
    const double dt = s.force_dt_;
    const double gx = s.settings_.gravity_x, gy = s.settings_.gravity_y;
    // Particle i's and each neighbour j's fields from one line (System::Body), not 8 arrays.
    const System::Body* __restrict bd = s.body_.data();
    double* __restrict fx = p.fx.data();
    double* __restrict fy = p.fy.data();
    double* __restrict tq = p.torque.data();
    const double* fxe = p.fx_ext.empty() ? nullptr : p.fx_ext.data();
    const double* fye = p.fy_ext.empty() ? nullptr : p.fy_ext.data();
    const std::uint32_t* __restrict off = nl.offset.data();
    const std::uint32_t* __restrict other = nl.other.data();
    const std::uint8_t* __restrict image = nl.image.data();
    double* __restrict shear = nl.shear.data();
    constexpr bool dash = Dash; // exact Verlet dashpot booking (Settings::exact_dissipation)
    double* __restrict dashpot = nl.dashpot.data();
    constexpr bool rolls = decltype(L::rolling)::active; // the list keeps the last torques
    double* __restrict roll = nl.roll.data();
    double sx[9], sy[9];
    for (std::uint8_t c = 0; c < 9; ++c) {
      sx[c] = nl.shift_x(c);
      sy[c] = nl.shift_y(c);
    }
    const std::vector<std::uint32_t>& start = s.block_start_;
    const long nb = static_cast<long>(start.size()) - 1;

    // 1. Pair forces, block by block.
#pragma omp for schedule(static)
    for (long b = 0; b < nb; ++b) {
      Tally tally;
      const std::uint32_t lo = start[static_cast<std::size_t>(b)];
      const std::uint32_t hi = start[static_cast<std::size_t>(b) + 1];
      std::vector<System::Far>* far = &s.far_[static_cast<std::size_t>(b * nb)];
      for (long c = 0; c < nb; ++c) {
        far[c].clear();
      }
      // Each force starts from gravity (+ the external force) `reach` particles ahead of the
      // pair loop, just before the first contribution to it, while its line is hot: a separate
      // initialising loop over a block evicts the block's forces before the pair loop comes.
      const std::uint32_t reach = nl.reach();
      std::uint32_t ready = lo; // forces [lo, ready) are initialised
      for (std::uint32_t i = lo; i < hi; ++i) {
        for (const std::uint32_t end = std::min(hi, i + reach + 1); ready < end; ++ready) {
          fx[ready] = bd[ready].m * gx;
          fy[ready] = bd[ready].m * gy;
          tq[ready] = 0.0;
          if (fxe) {
            fx[ready] += fxe[ready];
            fy[ready] += fye[ready];
          }
        }
        const System::Body& b_i = bd[i];
        const double xi = b_i.x, yi = b_i.y, ri = b_i.r, vxi = b_i.vx, vyi = b_i.vy, wi = b_i.w;
        const double imi = b_i.im;
        double fxi = 0.0, fyi = 0.0, ti = 0.0;
        for (std::uint32_t e = off[i]; e < off[i + 1]; ++e) {
          const std::uint32_t j = other[e];
          const System::Body& b_j = bd[j];
          double dx = xi - b_j.x, dy = yi - b_j.y;
          if constexpr (Periodic) {
            dx -= sx[image[e]];
            dy -= sy[image[e]];
          }
          const double rj = b_j.r;
          const double rsum = ri + rj;
          const double r2 = dx * dx + dy * dy;
          if (r2 >= rsum * rsum) {
            if constexpr (L::tangential_type::active) {
              // Only the step a contact opens holds a displacement to release: the other open
              // pairs (most of a loose bed's) neither book nor write.
              if (shear[e] != 0.0) {
                tally.dissipated_tangential += law.released(shear[e]);
                shear[e] = 0.0;
              }
            }
            if constexpr (dash) {
              double* d = dashpot + 2 * e;
              if (d[0] != 0.0 || d[1] != 0.0) { // opened in this step's drift
                const double r = std::sqrt(r2), nx = dx / r, ny = dy / r;
                const double dvx = vxi - b_j.vx, dvy = vyi - b_j.vy;
                law.opened(dvx * nx + dvy * ny, (nx * dvy - ny * dvx) - (wi * ri + b_j.w * rj), dt,
                           d, tally);
              }
            }
            if constexpr (rolls) {
              if (roll[e] != 0.0) {
                law.opened_rolling(wi - b_j.w, dt, roll[e], tally);
              }
            }
            continue;
          }
          const double r = std::sqrt(r2);
          const double inv_r = 1.0 / r;
          const double nx = dx * inv_r, ny = dy * inv_r;
          const double r_eff = ri * rj / rsum;
          double cfx, cfy, cti, ctj;
          // The effective mass from the inverse masses (the value the list once stored per
          // entry): a division costs less than 8 bytes per entry and step from memory.
          law.evaluate(nx, ny, rsum - r, r_eff, 1.0 / (imi + b_j.im), ri, rj, vxi - b_j.vx,
                       vyi - b_j.vy, wi, b_j.w, dt, shear[e], cfx, cfy, cti, ctj, tally,
                       dash ? dashpot + 2 * e : nullptr, rolls ? roll + e : nullptr);
          fxi += cfx;
          fyi += cfy;
          ti += cti;
          if (j >= lo && j < hi) {
            fx[j] -= cfx;
            fy[j] -= cfy;
            tq[j] += ctj;
          } else {
            far[block_of(start, j)].push_back({j, -cfx, -cfy, ctj});
          }
        }
        fx[i] += fxi;
        fy[i] += fyi;
        tq[i] += ti;
      }
      System::BlockSums& sum = s.block_sums_[static_cast<std::size_t>(b)];
      sum.en = tally.elastic_normal;
      sum.et = tally.elastic_tangential;
      sum.dn = tally.dissipated_normal;
      sum.dtg = tally.dissipated_tangential;
      sum.dr = tally.dissipated_rolling;
    }

    // 2. Contributions across block borders, in source-block order; then walls (few entries).
    // No barrier after it: the caller's (the region's end) closes the step.
#pragma omp for schedule(static) nowait
    for (long b = 0; b < nb; ++b) {
      for (long c = 0; c < nb; ++c) {
        for (const System::Far& f : s.far_[static_cast<std::size_t>(c * nb + b)]) {
          fx[f.j] += f.fx;
          fy[f.j] += f.fy;
          tq[f.j] += f.t;
        }
      }
      const std::uint32_t lo = start[static_cast<std::size_t>(b)];
      const std::uint32_t hi = start[static_cast<std::size_t>(b) + 1];
      const auto k0 = static_cast<std::size_t>(
          std::lower_bound(nl.wall_particle.begin(), nl.wall_particle.end(), lo) -
          nl.wall_particle.begin());
      const auto k1 = static_cast<std::size_t>(
          std::lower_bound(nl.wall_particle.begin(), nl.wall_particle.end(), hi) -
          nl.wall_particle.begin());
      Tally wt;
      double* wdash = nl.wall_dashpot.data();
      for (std::size_t k = k0; k < k1; ++k) {
        const std::uint32_t i = nl.wall_particle[k];
        const System::Body& b_i = bd[i];
        double d, nx, ny;
        s.walls_[nl.wall_index[k]].closest(b_i.x, b_i.y, d, nx, ny);
        const double ri = b_i.r;
        if (d >= ri) {
          if (nl.wall_shear[k] != 0.0) { // as for pairs: only in the step the contact opens
            wt.dissipated_tangential += law.released(nl.wall_shear[k]);
            nl.wall_shear[k] = 0.0;
          }
          if constexpr (dash) {
            double* dp = wdash + 2 * k;
            if (dp[0] != 0.0 || dp[1] != 0.0) {
              law.opened(b_i.vx * nx + b_i.vy * ny, (nx * b_i.vy - ny * b_i.vx) - b_i.w * ri, dt,
                         dp, wt);
            }
          }
          if constexpr (rolls) {
            if (nl.wall_roll[k] != 0.0) {
              law.opened_rolling(b_i.w, dt, nl.wall_roll[k], wt);
            }
          }
          continue;
        }
        double cfx, cfy, cti, ctj;
        law.template evaluate<true>(nx, ny, ri - d, ri, b_i.m, ri, 0.0, b_i.vx, b_i.vy, b_i.w, 0.0,
                                    dt, nl.wall_shear[k], cfx, cfy, cti, ctj, wt,
                                    dash ? wdash + 2 * k : nullptr,
                                    rolls ? &nl.wall_roll[k] : nullptr);
        fx[i] += cfx;
        fy[i] += cfy;
        tq[i] += cti;
      }
      System::BlockSums& sum = s.block_sums_[static_cast<std::size_t>(b)];
      sum.en += wt.elastic_normal;
      sum.et += wt.elastic_tangential;
      sum.dn += wt.dissipated_normal;
      sum.dtg += wt.dissipated_tangential;
      sum.dr += wt.dissipated_rolling;
    }
  }
};

void System::combine_contact_sums() {
  // Block (or polygon chunk) order, so the ledger is thread-independent too.
  Tally t;
  for (const BlockSums& u : kernel_team_ ? block_sums_ : chunk_sums_) {
    t.elastic_normal += u.en;
    t.elastic_tangential += u.et;
    t.dissipated_normal += u.dn;
    t.dissipated_tangential += u.dtg;
    t.dissipated_rolling += u.dr;
  }
  ledger_.elastic_normal = t.elastic_normal;
  ledger_.elastic_tangential = t.elastic_tangential;
  ledger_.dissipated_normal += t.dissipated_normal;
  ledger_.dissipated_tangential += t.dissipated_tangential;
  ledger_.dissipated_rolling += t.dissipated_rolling;
}

void System::choose_kernel() {
  const bool periodic = domain_.periodic_x || domain_.periodic_y;
  kernel_team_ = !p_.has_polygons();
  // The disc kernels keep each contact's last dashpot forces when asked and there is one.
  keep_dashpot_ = kernel_team_ && settings_.exact_dissipation &&
                  contact::with_models(law_, []<class N, class D, class T, class R>(
                                                 std::type_identity<N>, std::type_identity<D>,
                                                 std::type_identity<T>, std::type_identity<R>) {
                    return contact::Law<N, D, T, R>::has_dashpot;
                  });
  keep_roll_ = kernel_team_ && law_.rolling != RollingModel::None;
  if (p_.has_polygons()) { // only then: disc scenes keep their kernels as they were
    kernel_ = polygon_kernel(*this, periodic);
    return;
  }
  // One compiled kernel per combination of sub-models (and periodic or not).
  kernel_ = contact::with_models(
      law_,
      [periodic]<class N, class D, class T, class R>(std::type_identity<N>, std::type_identity<D>,
                                                     std::type_identity<T>,
                                                     std::type_identity<R>) -> void (*)(System&) {
        using L = contact::Law<N, D, T, R>;
        return periodic ? &ForceKernel<L, true, true>::run : &ForceKernel<L, false, true>::run;
      });
}

} // namespace dem
