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
//
// A block's pairs go one of two ways (System::choose_pair_pass; Settings::pair_pass): the
// branching pass tests each entry and evaluates the law where it touches; the vectorised pass
// picks a chunk's touching entries without a branch, evaluates the law on them in SIMD lanes
// (eight with AVX-512) into buffers, then books state, energy and forces in list order. Both do the
// same arithmetic in the same order (this file is compiled with neither contraction nor
// straight-line vectorising: dem_solver/CMakeLists.txt), so they give the same bits and
// only their speed differs: the branch costs a bed whose contacts open and close at random a
// misprediction per entry, the buffers cost a lattice whose branches predict.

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

// The pair pass runs over chunks of kChunk particles: their kept entries and the law's outputs
// for them stay in the core's near caches between the chunk's three passes.
constexpr std::uint32_t kChunk = 256;

// The law's outputs for one chunk's kept entries, one array per figure.
struct Outputs {
  double *touch, *fx, *fy, *ti, *tj, *shear, *en, *dn, *et, *dtg, *dr, *roll, *d0, *d1;
};
constexpr std::size_t kOutputs = 14;

// One thread's buffers for the chunk it works on; they grow to the largest chunk and stay
// (no allocation in the step loop once a run's chunks have been seen).
struct Scratch {
  std::vector<std::uint32_t> entry, owner;
  std::vector<double> sep_x, sep_y, out;
  std::size_t capacity = 0;
  void reserve(std::size_t n) {
    if (n > capacity) {
      capacity = 2 * n;
      entry.resize(capacity);
      owner.resize(capacity);
      sep_x.resize(capacity);
      sep_y.resize(capacity);
      out.resize(kOutputs * capacity);
    }
  }
  Outputs outputs() {
    double* b = out.data();
    const std::size_t c = capacity;
    return {b,         b + c,     b + 2 * c, b + 3 * c,  b + 4 * c,  b + 5 * c,  b + 6 * c,
            b + 7 * c, b + 8 * c, b + 9 * c, b + 10 * c, b + 11 * c, b + 12 * c, b + 13 * c};
  }
};

Scratch& scratch() {
  thread_local Scratch s; // the team's threads live as long as the process
  return s;
}

} // namespace

template <class L, bool Periodic, bool Team> struct ForceKernel {
  static_assert(Team, "the disc kernels are team kernels; polygon_contact.cpp has its own");

  static void run(System& s) {
    // One branch per step; inside, the dashpot booking is compiled in or out.
    const bool dash = L::has_dashpot && s.keep_dashpot_;
    if (s.vector_pass_) {
      dash ? body<L::has_dashpot, true>(s) : body<false, true>(s);
    } else {
      dash ? body<L::has_dashpot, false>(s) : body<false, false>(s);
    }
  }

  template <bool Dash, bool Vector> static void body(System& s) {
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
      const auto start_forces_to = [&](std::uint32_t end) {
        for (; ready < end; ++ready) {
          fx[ready] = bd[ready].m * gx;
          fy[ready] = bd[ready].m * gy;
          tq[ready] = 0.0;
          if (fxe) {
            fx[ready] += fxe[ready];
            fy[ready] += fye[ready];
          }
        }
      };
      // j's share of a pair's force: straight into a particle of this block, else buffered.
      const auto to_j = [&](std::uint32_t j, double cfx, double cfy, double ctj) {
        if (j >= lo && j < hi) {
          fx[j] -= cfx;
          fy[j] -= cfy;
          tq[j] += ctj;
        } else {
          far[block_of(start, j)].push_back({j, -cfx, -cfy, ctj});
        }
      };
      // An entry that no longer touches: what its contact held is booked and cleared. Only
      // the step a contact opens holds anything (the other open pairs, most of a loose bed's,
      // neither book nor write).
      const auto release = [&](std::uint32_t e, const System::Body& b_i, const System::Body& b_j,
                               double dx, double dy, Tally& t) {
        if constexpr (L::tangential_type::active) {
          if (shear[e] != 0.0) {
            t.dissipated_tangential += law.released(shear[e]);
            shear[e] = 0.0;
          }
        }
        if constexpr (dash) {
          double* d = dashpot + 2 * e;
          if (d[0] != 0.0 || d[1] != 0.0) { // opened in this step's drift
            const double r = std::sqrt(dx * dx + dy * dy), nx = dx / r, ny = dy / r;
            const double dvx = b_i.vx - b_j.vx, dvy = b_i.vy - b_j.vy;
            law.opened(dvx * nx + dvy * ny, (nx * dvy - ny * dvx) - (b_i.w * b_i.r + b_j.w * b_j.r),
                       dt, d, t);
          }
        }
        if constexpr (rolls) {
          if (roll[e] != 0.0) {
            law.opened_rolling(b_i.w - b_j.w, dt, roll[e], t);
          }
        }
      };
      if constexpr (!Vector) {
        for (std::uint32_t i = lo; i < hi; ++i) {
          start_forces_to(std::min(hi, i + reach + 1));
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
              release(e, b_i, b_j, dx, dy, tally);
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
            to_j(j, cfx, cfy, ctj);
          }
          fx[i] += fxi;
          fy[i] += fyi;
          tq[i] += ti;
        }
      } else {
        Scratch& sc = scratch();
        for (std::uint32_t c0 = lo; c0 < hi; c0 += kChunk) {
          const std::uint32_t c1 = std::min(hi, c0 + kChunk);
          sc.reserve(off[c1] - off[c0]);
          std::uint32_t* __restrict kept = sc.entry.data();
          std::uint32_t* __restrict owner = sc.owner.data();
          double* __restrict sep_x = sc.sep_x.data(); // i's centre less j's (periodic image)
          double* __restrict sep_y = sc.sep_y.data();
          std::uint32_t kept_end[kChunk]; // kept entries of particle c0 + k end at kept_end[k]

          // 1a. The entries that need the law or a release (touching, or holding a history to
          // book as the contact opens), kept in list order without a branch: a bed's pairs
          // open and close from step to step, and a mispredicted test per entry costs more
          // than the test.
          std::uint32_t n = 0;
          for (std::uint32_t i = c0; i < c1; ++i) {
            const double xi = bd[i].x, yi = bd[i].y, ri = bd[i].r;
            for (std::uint32_t e = off[i]; e < off[i + 1]; ++e) {
              const System::Body& b_j = bd[other[e]];
              double dx = xi - b_j.x, dy = yi - b_j.y;
              if constexpr (Periodic) {
                dx -= sx[image[e]];
                dy -= sy[image[e]];
              }
              const double rsum = ri + b_j.r;
              bool keep = dx * dx + dy * dy < rsum * rsum;
              if constexpr (L::tangential_type::active) {
                keep |= shear[e] != 0.0;
              }
              if constexpr (dash) {
                keep |= (dashpot[2 * e] != 0.0) | (dashpot[2 * e + 1] != 0.0);
              }
              if constexpr (rolls) {
                keep |= roll[e] != 0.0;
              }
              kept[n] = e;
              owner[n] = i;
              sep_x[n] = dx;
              sep_y[n] = dy;
              n += keep ? 1u : 0u;
            }
            kept_end[i - c0] = n;
          }

          // 1b. The law on every kept entry, lanes side by side (an open one's lane is computed
          // and not used). Its arithmetic is as written (this file is compiled without
          // contraction), so a lane gives the bits a scalar evaluation gives.
          Outputs o = sc.outputs();
#pragma omp simd
          for (std::uint32_t q = 0; q < n; ++q) {
            const std::uint32_t e = kept[q];
            const System::Body& b_i = bd[owner[q]];
            const System::Body& b_j = bd[other[e]];
            const double dx = sep_x[q], dy = sep_y[q];
            const double ri = b_i.r, rj = b_j.r;
            const double rsum = ri + rj;
            const double r2 = dx * dx + dy * dy;
            o.touch[q] = r2 < rsum * rsum ? 1.0 : 0.0;
            const double r = std::sqrt(r2);
            const double inv_r = 1.0 / r;
            const double nx = dx * inv_r, ny = dy * inv_r;
            const double r_eff = ri * rj / rsum;
            double cfx, cfy, cti, ctj;
            Tally t;
            double sh = shear[e];
            double rl = rolls ? roll[e] : 0.0;
            double dp[2] = {dash ? dashpot[2 * e] : 0.0, dash ? dashpot[2 * e + 1] : 0.0};
            // The effective mass from the inverse masses (the value the list once stored per
            // entry): a division costs less than 8 bytes per entry and step from memory.
            law.evaluate(nx, ny, rsum - r, r_eff, 1.0 / (b_i.im + b_j.im), ri, rj, b_i.vx - b_j.vx,
                         b_i.vy - b_j.vy, b_i.w, b_j.w, dt, sh, cfx, cfy, cti, ctj, t,
                         dash ? dp : nullptr, rolls ? &rl : nullptr);
            o.fx[q] = cfx;
            o.fy[q] = cfy;
            o.ti[q] = cti;
            o.tj[q] = ctj;
            o.shear[q] = sh;
            o.en[q] = t.elastic_normal;
            if constexpr (decltype(L::damping)::active) {
              o.dn[q] = t.dissipated_normal;
            }
            if constexpr (L::tangential_type::active) {
              o.et[q] = t.elastic_tangential;
              o.dtg[q] = t.dissipated_tangential;
            }
            if constexpr (rolls) {
              o.dr[q] = t.dissipated_rolling;
              o.roll[q] = rl;
            }
            if constexpr (dash) {
              o.d0[q] = dp[0];
              o.d1[q] = dp[1];
            }
          }

          // 1c. In list order: the state, the energy figures and the forces, summed as one pass
          // over the entries would sum them.
          std::uint32_t k = 0;
          for (std::uint32_t i = c0; i < c1; ++i) {
            start_forces_to(std::min(hi, i + reach + 1));
            double fxi = 0.0, fyi = 0.0, ti = 0.0;
            for (; k < kept_end[i - c0]; ++k) {
              const std::uint32_t e = kept[k];
              const std::uint32_t j = other[e];
              if (o.touch[k] == 0.0) {
                release(e, bd[i], bd[j], sep_x[k], sep_y[k], tally);
                continue;
              }
              shear[e] = o.shear[k];
              tally.elastic_normal += o.en[k];
              if constexpr (decltype(L::damping)::active) {
                tally.dissipated_normal += o.dn[k];
              }
              if constexpr (L::tangential_type::active) {
                tally.elastic_tangential += o.et[k];
                tally.dissipated_tangential += o.dtg[k];
              }
              if constexpr (rolls) {
                tally.dissipated_rolling += o.dr[k];
                roll[e] = o.roll[k];
              }
              if constexpr (dash) {
                dashpot[2 * e] = o.d0[k];
                dashpot[2 * e + 1] = o.d1[k];
              }
              const double cfx = o.fx[k], cfy = o.fy[k], ctj = o.tj[k];
              fxi += cfx;
              fyi += cfy;
              ti += o.ti[k];
              to_j(j, cfx, cfy, ctj);
            }
            fx[i] += fxi;
            fy[i] += fyi;
            tq[i] += ti;
          }
        }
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
