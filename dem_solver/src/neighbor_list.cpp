#include "dem/neighbor_list.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

namespace dem {

namespace {

std::uint64_t pair_key(std::int64_t a, std::int64_t b) {
  const auto lo = static_cast<std::uint64_t>(std::min(a, b));
  const auto hi = static_cast<std::uint64_t>(std::max(a, b));
  return (lo << 32) | hi;
}

std::uint64_t wall_key(std::int64_t a, std::uint32_t wall) {
  return (static_cast<std::uint64_t>(a) << 16) | wall;
}

double wrap(double v, double lo, double len) {
  if (v >= lo && v < lo + len) {
    return v;
  }
  double w = lo + std::fmod(v - lo, len);
  if (w < lo) {
    w += len;
  }
  if (w >= lo + len) { // fmod round-off at the upper end
    w = lo;
  }
  return w;
}

struct Axis {
  double origin = 0.0, width = 1.0;
  int n = 1;
  bool periodic = false;
};

Axis make_axis(bool periodic, double lo, double hi, const std::vector<double>& v, double cutoff,
               const char* name) {
  Axis a;
  a.periodic = periodic;
  if (periodic) {
    const double len = hi - lo;
    a.n = static_cast<int>(std::floor(len / cutoff));
    if (a.n < 3) {
      throw std::invalid_argument(std::string("periodic ") + name + " length " +
                                  std::to_string(len) + " m is shorter than 3 neighbour cutoffs (" +
                                  std::to_string(3 * cutoff) + " m)");
    }
    a.origin = lo;
    a.width = len / a.n;
    return a;
  }
  double mn = v.empty() ? 0.0 : v[0], mx = mn;
  for (double q : v) {
    mn = std::min(mn, q);
    mx = std::max(mx, q);
  }
  a.origin = mn;
  a.n = static_cast<int>(std::floor((mx - mn) / cutoff)) + 1;
  a.width = cutoff;
  return a;
}

// Pieces of a build's loops: a fixed number for a size (not the thread count), so the list is
// the same whatever runs them. ~512 particles each (two threads taking 9 pieces of 2e4
// particles could do no better than 9/5 = 1.8x), at most 64 (256 pieces of 1e5 particles
// made the build slower on two threads).
std::size_t chunk_count(std::size_t n) {
  return std::clamp<std::size_t>(n / 512, 1, 64);
}

// Runs f(c) for every chunk c as tasks: inside a parallel region (the System's step, where
// the build runs in a `single`) the team's other threads take them while they wait at the
// single's barrier; outside one the calling thread runs them all. Returns when all are done.
template <class F> void for_each_chunk(std::size_t n_chunks, const F& f) {
#pragma omp taskloop grainsize(1) default(shared) if (n_chunks > 1)
  for (std::size_t c = 0; c < n_chunks; ++c) {
    f(c);
  }
}

constexpr std::uint32_t kNone = ~std::uint32_t{0};

int cell_coord(const Axis& a, double v) {
  int c = static_cast<int>((v - a.origin) / a.width);
  return std::clamp(c, 0, a.n - 1);
}

} // namespace

void NeighborList::save_history(const Particles& p) {
  saved_ = history(p); // sorted by key; empty when nothing is built for these particles yet
  saved_wall_ = wall_history(p);
  saved_valid_ = true;
}

std::vector<NeighborList::HistoryRecord> NeighborList::history(const Particles& p) const {
  std::vector<HistoryRecord> out;
  const std::size_t n = p.size();
  if (offset.size() != n + 1) {
    return out;
  }
  const bool dash = dashpot.size() == 2 * other.size();
  const bool rolls = roll.size() == other.size();
  for (std::size_t i = 0; i < n; ++i) {
    for (std::uint32_t e = offset[i]; e < offset[i + 1]; ++e) {
      const double dn = dash ? dashpot[2 * e] : 0.0, dt = dash ? dashpot[2 * e + 1] : 0.0;
      const double m = rolls ? roll[e] : 0.0;
      if (shear[e] != 0.0 || dn != 0.0 || dt != 0.0 || m != 0.0) {
        out.push_back({pair_key(p.id[i], p.id[other[e]]), shear[e], dn, dt, m});
      }
    }
  }
  std::sort(out.begin(), out.end(),
            [](const HistoryRecord& a, const HistoryRecord& b) { return a.key < b.key; });
  return out;
}

std::vector<NeighborList::HistoryRecord> NeighborList::wall_history(const Particles& p) const {
  std::vector<HistoryRecord> out;
  if (offset.size() != p.size() + 1) {
    return out;
  }
  const bool wdash = wall_dashpot.size() == 2 * wall_particle.size();
  const bool wrolls = wall_roll.size() == wall_particle.size();
  for (std::size_t k = 0; k < wall_particle.size(); ++k) {
    const double dn = wdash ? wall_dashpot[2 * k] : 0.0, dt = wdash ? wall_dashpot[2 * k + 1] : 0.0;
    const double m = wrolls ? wall_roll[k] : 0.0;
    if (wall_shear[k] != 0.0 || dn != 0.0 || dt != 0.0 || m != 0.0) {
      out.push_back({wall_key(p.id[wall_particle[k]], wall_index[k]), wall_shear[k], dn, dt, m});
    }
  }
  std::sort(out.begin(), out.end(),
            [](const HistoryRecord& a, const HistoryRecord& b) { return a.key < b.key; });
  return out;
}

void NeighborList::adopt_history(std::vector<HistoryRecord> pairs,
                                 std::vector<HistoryRecord> walls) {
  auto by_key = [](const HistoryRecord& a, const HistoryRecord& b) { return a.key < b.key; };
  std::sort(pairs.begin(), pairs.end(), by_key);
  std::sort(walls.begin(), walls.end(), by_key);
  saved_ = std::move(pairs);
  saved_wall_ = std::move(walls);
  saved_valid_ = true;
}

void NeighborList::build(Particles& p, const Domain& domain, const std::vector<Wall>& walls,
                         double skin, bool keep_dashpot, bool keep_roll, bool sort) {
  const std::size_t n = p.size();
  const std::size_t n_chunks = chunk_count(n);
  const auto lo = [&](std::size_t c) { return n * c / n_chunks; };

  // 1. Keep the history of live contacts: storage order is about to change. Normally the list
  // still matches the storage, so it becomes the old list, searched through each particle's
  // old storage index (old_index_, a short scan per entry); after a removal or a restart the
  // history comes by id pair (saved_, a binary search per entry).
  const bool from_old_list = !saved_valid_ && offset.size() == n + 1;
  if (from_old_list) { // the list as it is becomes the old one: no copy
    offset.swap(old_offset_);
    other.swap(old_other_);
    shear.swap(old_shear_);
    dashpot.swap(old_dashpot_);
    old_dash_ = old_dashpot_.size() == 2 * old_other_.size();
    roll.swap(old_roll_);
    old_roll_kept_ = old_roll_.size() == old_other_.size();
    wall_index.swap(old_wall_index_);
    wall_shear.swap(old_wall_shear_);
    wall_dashpot.swap(old_wall_dashpot_);
    old_wall_dash_ = old_wall_dashpot_.size() == 2 * old_wall_index_.size();
    wall_roll.swap(old_wall_roll_);
    old_wall_roll_kept_ = old_wall_roll_.size() == old_wall_index_.size();
    old_wall_start_.assign(n + 1, 0); // wall entries are sorted by particle
    for (const std::uint32_t i : wall_particle) {
      ++old_wall_start_[i + 1];
    }
    for (std::size_t k = 0; k < n; ++k) {
      old_wall_start_[k + 1] += old_wall_start_[k];
    }
  } else if (!saved_valid_) {
    saved_.clear(); // nothing built for these particles: no history
    saved_wall_.clear();
  }
  saved_valid_ = false;

  // 2. Periodic coordinates back into the box; image codes below assume it.
  if (domain.periodic_x) {
    for (auto& v : p.x) {
      v = wrap(v, domain.xmin, domain.lx());
    }
  }
  if (domain.periodic_y) {
    for (auto& v : p.y) {
      v = wrap(v, domain.ymin, domain.ly());
    }
  }

  // 3. Cells at least one cutoff wide (cap their number so a stray particle cannot explode it).
  double rmax = 0.0;
  for (double r : p.radius) {
    rmax = std::max(rmax, r);
  }
  double cutoff = 2.0 * rmax + skin;
  Axis ax = make_axis(domain.periodic_x, domain.xmin, domain.xmax, p.x, cutoff, "x");
  Axis ay = make_axis(domain.periodic_y, domain.ymin, domain.ymax, p.y, cutoff, "y");
  const double max_cells = std::max<double>(4.0 * static_cast<double>(n), 64.0);
  while (static_cast<double>(ax.n) * ay.n > max_cells) {
    cutoff *= 1.5;
    ax = make_axis(domain.periodic_x, domain.xmin, domain.xmax, p.x, cutoff, "x");
    ay = make_axis(domain.periodic_y, domain.ymin, domain.ymax, p.y, cutoff, "y");
  }
  const std::size_t n_cells = static_cast<std::size_t>(ax.n) * static_cast<std::size_t>(ay.n);
  for (int c = 0; c < 9; ++c) {
    shift_x_[c] = (c % 3 - 1) * domain.lx();
    shift_y_[c] = (c / 3 - 1) * domain.ly();
  }

  // 4. Stable counting sort by cell (row-major), then reorder every particle array.
  cell_of_.resize(n);
  for_each_chunk(n_chunks, [&](std::size_t ch) {
    for (std::size_t i = lo(ch); i < lo(ch + 1); ++i) {
      cell_of_[i] =
          static_cast<std::uint32_t>(cell_coord(ay, p.y[i]) * ax.n + cell_coord(ax, p.x[i]));
    }
  });
  cell_start_.assign(n_cells + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    ++cell_start_[cell_of_[i] + 1];
  }
  for (std::size_t c = 0; c < n_cells; ++c) {
    cell_start_[c + 1] += cell_start_[c];
  }
  count_.assign(cell_start_.begin(), cell_start_.end() - 1);
  perm_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    perm_[count_[cell_of_[i]]++] = static_cast<std::uint32_t>(i);
  }
  old_index_.resize(n);
  if (sort) {
    p.permute(perm_, scratch_);
    std::vector<std::uint32_t>& sorted_cell = count_;
    sorted_cell.resize(n);
    for (std::size_t k = 0; k < n; ++k) {
      sorted_cell[k] = cell_of_[perm_[k]];
    }
    cell_of_.swap(sorted_cell);
    old_index_.swap(perm_); // new storage index k held old index perm[k]
    perm_.resize(n);
    std::iota(perm_.begin(), perm_.end(), 0u); // storage is now in cell order
  } else {
    std::iota(old_index_.begin(), old_index_.end(), 0u);
  }
  // cell_members_[cell_start_[c] ..] are the particles of cell c (the identity when sorted).
  cell_members_.swap(perm_);

  // 5. Half stencil: own cell (j > i) and E, NW, N, NE; each chunk of particles into its own
  // buffer, joined in chunk order, so the list is the same for any number of threads.
  static constexpr int kStencil[5][2] = {{0, 0}, {1, 0}, {-1, 1}, {0, 1}, {1, 1}};
  const bool periodic = domain.periodic_x || domain.periodic_y;
  offset.resize(n + 1);
  offset[0] = 0;
  const std::uint32_t* member = cell_members_.data();
  const bool grouped = !p.group_of_id.empty();
  if (!sort) { // the slot of each particle in the cell order
    count_.resize(n);
    for (std::size_t k = 0; k < n; ++k) {
      count_[member[k]] = static_cast<std::uint32_t>(k);
    }
  }
  chunks_.resize(n_chunks);
  for_each_chunk(n_chunks, [&](std::size_t ch) {
    Chunk& out = chunks_[ch];
    // Each candidate is written and kept or overwritten without a branch: a bed's
    // candidates pass the distance test at random, and a mispredicted test costs more than
    // the write. `w` entries are kept; the buffers grow ahead of the writes.
    std::size_t w = 0;
    const auto room = [&](std::size_t more) {
      if (w + more > out.other.size()) {
        out.other.resize(2 * (w + more));
      }
      if (periodic && out.image.size() < out.other.size()) {
        out.image.resize(out.other.size());
      }
    };
    for (std::size_t i = lo(ch); i < lo(ch + 1); ++i) {
      const int cx = static_cast<int>(cell_of_[i] % static_cast<std::uint32_t>(ax.n));
      const int cy = static_cast<int>(cell_of_[i] / static_cast<std::uint32_t>(ax.n));
      const double xi = p.x[i], yi = p.y[i], ri = p.radius[i];
      for (const auto& s : kStencil) {
        int nx = cx + s[0], ny = cy + s[1], ix = 0, iy = 0;
        if (nx < 0 || nx >= ax.n) {
          if (!ax.periodic) {
            continue;
          }
          ix = nx < 0 ? -1 : 1;
          nx -= ix * ax.n;
        }
        if (ny >= ay.n) {
          if (!ay.periodic) {
            continue;
          }
          iy = 1;
          ny -= ay.n;
        }
        const std::uint8_t code = static_cast<std::uint8_t>((ix + 1) + 3 * (iy + 1));
        const double sx = shift_x_[code], sy = shift_y_[code];
        const std::size_t c = static_cast<std::size_t>(ny) * ax.n + nx;
        std::size_t first = cell_start_[c];
        if (s[0] == 0 && s[1] == 0) {
          first = (sort ? i : count_[i]) + 1;
        }
        const std::size_t end = cell_start_[c + 1];
        room(end > first ? end - first : 0);
        std::uint32_t* __restrict kept = out.other.data();
        std::uint8_t* __restrict kept_image = periodic ? out.image.data() : nullptr;
        for (std::size_t k = first; k < end; ++k) {
          const std::size_t j = member[k];
          const double dx = xi - p.x[j] - sx, dy = yi - p.y[j] - sy;
          const double reach = ri + p.radius[j] + skin;
          bool keep = dx * dx + dy * dy < reach * reach;
          if (grouped) {
            keep = keep && !p.apart(i, j);
          }
          kept[w] = static_cast<std::uint32_t>(j);
          if (periodic) {
            kept_image[w] = code;
          }
          w += keep ? 1 : 0;
        }
      }
      offset[i + 1] = static_cast<std::uint32_t>(w); // within the chunk
    }
    out.kept = w;
  });
  std::size_t total = 0;
  for (auto& ch : chunks_) {
    ch.base = total;
    total += ch.kept;
  }
  other.resize(total);
  image.resize(periodic ? total : 0);
  shear.resize(total);
  dashpot.resize(keep_dashpot ? 2 * total : 0);
  roll.resize(keep_roll ? total : 0);
  // The disc kernels divide the inverse masses instead of loading m_eff: only polygons use it.
  const bool polygons = p.has_polygons();
  m_eff.resize(polygons ? total : 0);
  apart_edge.assign(polygons ? total : 0, 0);

  // 6. Join the chunks, and bring the history back, from the old list or by id pair.
  const auto by_key = [](const Saved& a, const Saved& b) { return a.key < b.key; };
  for_each_chunk(n_chunks, [&](std::size_t ch) {
    Chunk& out = chunks_[ch];
    const auto base = static_cast<std::uint32_t>(out.base);
    const auto kept = static_cast<std::ptrdiff_t>(out.kept);
    std::copy(out.other.begin(), out.other.begin() + kept, other.begin() + base);
    if (periodic) {
      std::copy(out.image.begin(), out.image.begin() + kept, image.begin() + base);
    }
    std::uint32_t far = 0;
    for (std::size_t i = lo(ch); i < lo(ch + 1); ++i) {
      offset[i + 1] += base;
      const std::uint32_t first = i == lo(ch) ? base : offset[i];
      for (std::uint32_t e = first; e < offset[i + 1]; ++e) {
        const std::uint32_t j = other[e];
        if (j > i) {
          far = std::max(far, j - static_cast<std::uint32_t>(i));
        }
        if (polygons) {
          m_eff[e] = 1.0 / (p.inv_mass[i] + p.inv_mass[j]);
        }
        double sh = 0.0, dn = 0.0, dt = 0.0, m = 0.0;
        if (from_old_list) { // the old entry of the pair, under either particle
          const std::uint32_t oi = old_index_[i], oj = old_index_[j];
          std::uint32_t found = kNone;
          for (std::uint32_t r = old_offset_[oi]; r < old_offset_[oi + 1]; ++r) {
            if (old_other_[r] == oj) {
              found = r;
              break;
            }
          }
          if (found == kNone) {
            for (std::uint32_t r = old_offset_[oj]; r < old_offset_[oj + 1]; ++r) {
              if (old_other_[r] == oi) {
                found = r;
                break;
              }
            }
          }
          if (found != kNone) {
            sh = old_shear_[found];
            if (old_dash_) {
              dn = old_dashpot_[2 * found], dt = old_dashpot_[2 * found + 1];
            }
            if (old_roll_kept_) {
              m = old_roll_[found];
            }
          }
        } else if (!saved_.empty()) {
          const auto key = pair_key(p.id[i], p.id[j]);
          auto it =
              std::lower_bound(saved_.begin(), saved_.end(), Saved{key, 0.0, 0.0, 0.0}, by_key);
          if (it != saved_.end() && it->key == key) {
            sh = it->shear, dn = it->dn, dt = it->dt, m = it->roll;
          }
        }
        shear[e] = sh;
        if (keep_dashpot) {
          dashpot[2 * e] = dn;
          dashpot[2 * e + 1] = dt;
        }
        if (keep_roll) {
          roll[e] = m;
        }
      }
    }
    out.reach = far;
  });
  reach_ = 0;
  for (const auto& ch : chunks_) {
    reach_ = std::max(reach_, ch.reach);
  }

  // 7. Wall entries, by particle then wall. Only walls that can come within r + skin of the
  // centre are measured (WallGrid): the annulus scenes have hundreds of chords, and measuring
  // each against every particle cost more than the rest of the build.
  wall_grid_.build(walls, rmax + skin, cutoff, n);
  for_each_chunk(walls.empty() ? 0 : n_chunks, [&](std::size_t ch) {
    Chunk& out = chunks_[ch];
    out.wall_particle.clear();
    out.wall_index.clear();
    out.wall_history.clear();
    for (std::size_t i = lo(ch); i < lo(ch + 1); ++i) {
      for (const std::uint32_t w : wall_grid_.candidates(p.x[i], p.y[i])) {
        double d, wnx, wny;
        walls[w].closest(p.x[i], p.y[i], d, wnx, wny);
        if (d < p.radius[i] + skin) {
          out.wall_particle.push_back(static_cast<std::uint32_t>(i));
          out.wall_index.push_back(w);
          Saved s{0, 0.0, 0.0, 0.0};
          if (from_old_list) {
            const std::uint32_t o = old_index_[i];
            for (std::uint32_t r = old_wall_start_[o]; r < old_wall_start_[o + 1]; ++r) {
              if (old_wall_index_[r] == w) {
                s.shear = old_wall_shear_[r];
                if (old_wall_dash_) {
                  s.dn = old_wall_dashpot_[2 * r], s.dt = old_wall_dashpot_[2 * r + 1];
                }
                if (old_wall_roll_kept_) {
                  s.roll = old_wall_roll_[r];
                }
                break;
              }
            }
          } else if (!saved_wall_.empty()) {
            const auto key = wall_key(p.id[i], w);
            auto it = std::lower_bound(saved_wall_.begin(), saved_wall_.end(),
                                       Saved{key, 0.0, 0.0, 0.0}, by_key);
            if (it != saved_wall_.end() && it->key == key) {
              s = *it;
            }
          }
          out.wall_history.push_back(s);
        }
      }
    }
  });
  wall_particle.clear();
  wall_index.clear();
  wall_shear.clear();
  wall_dashpot.clear();
  wall_roll.clear();
  if (!walls.empty()) {
    for (const auto& ch : chunks_) {
      wall_particle.insert(wall_particle.end(), ch.wall_particle.begin(), ch.wall_particle.end());
      wall_index.insert(wall_index.end(), ch.wall_index.begin(), ch.wall_index.end());
      for (const Saved& s : ch.wall_history) {
        wall_shear.push_back(s.shear);
        if (keep_dashpot) {
          wall_dashpot.push_back(s.dn);
          wall_dashpot.push_back(s.dt);
        }
        if (keep_roll) {
          wall_roll.push_back(s.roll);
        }
      }
    }
  }

  x_ref = p.x;
  y_ref = p.y;
  ++n_builds_;
}

namespace {
template <class... V> std::size_t capacity_bytes(const V&... v) {
  return ((v.capacity() * sizeof(typename V::value_type)) + ...);
}
} // namespace

std::size_t NeighborList::bytes() const {
  std::size_t b =
      capacity_bytes(offset, other, image, shear, m_eff, apart_edge, dashpot, roll, wall_particle,
                     wall_index, wall_shear, wall_dashpot, wall_roll, x_ref, y_ref);
  b += capacity_bytes(cell_of_, cell_start_, perm_, count_, cell_members_, scratch_, old_index_,
                      old_offset_, old_other_, old_wall_start_, old_wall_index_, old_shear_,
                      old_dashpot_, old_roll_, old_wall_shear_, old_wall_dashpot_, old_wall_roll_,
                      saved_, saved_wall_);
  for (const Chunk& c : chunks_) {
    b += capacity_bytes(c.other, c.image, c.wall_particle, c.wall_index, c.wall_history);
  }
  return b;
}

void WallGrid::build(const std::vector<Wall>& walls, double reach, double cell, std::size_t n) {
  all_.resize(walls.size());
  std::iota(all_.begin(), all_.end(), 0u);
  lines_.clear();
  nx_ = ny_ = 0;
  // A segment's box grown by `reach`; a centre outside it is further than reach from it.
  double gx0 = 0.0, gx1 = 0.0, gy0 = 0.0, gy1 = 0.0;
  bool any = false;
  for (std::uint32_t w = 0; w < walls.size(); ++w) {
    const Wall& wl = walls[w];
    if (wl.kind == Wall::Kind::Line) {
      lines_.push_back(w);
      continue;
    }
    const double x0 = std::min(wl.x0, wl.x1) - reach, x1 = std::max(wl.x0, wl.x1) + reach;
    const double y0 = std::min(wl.y0, wl.y1) - reach, y1 = std::max(wl.y0, wl.y1) + reach;
    gx0 = any ? std::min(gx0, x0) : x0, gx1 = any ? std::max(gx1, x1) : x1;
    gy0 = any ? std::min(gy0, y0) : y0, gy1 = any ? std::max(gy1, y1) : y1;
    any = true;
  }
  if (!any || !(cell > 0.0) || !std::isfinite(gx1 - gx0 + gy1 - gy0)) {
    return; // lines only (or nothing to bound): every particle tests every wall
  }
  // Cells about one cutoff wide, at most ~4 per particle, as the particle cells.
  const double max_cells = std::max<double>(4.0 * static_cast<double>(n), 64.0);
  double h = cell;
  while (std::ceil((gx1 - gx0) / h) * std::ceil((gy1 - gy0) / h) > max_cells) {
    h *= 1.5;
  }
  x0_ = gx0, y0_ = gy0, h_ = h;
  x1_ = gx1, y1_ = gy1;
  nx_ = std::max(1, static_cast<int>(std::ceil((gx1 - gx0) / h)));
  ny_ = std::max(1, static_cast<int>(std::ceil((gy1 - gy0) / h)));
  // CSR of the walls per cell, each list in increasing wall index (the entry order), lines in
  // every cell. Two passes: count, then fill. Too many (long diagonal walls): test them all.
  const std::size_t n_cells = static_cast<std::size_t>(nx_) * static_cast<std::size_t>(ny_);
  start_.assign(n_cells + 1, 0);
  std::size_t total = 0;
  for (int pass = 0; pass < 2; ++pass) {
    for (std::uint32_t w = 0; w < walls.size(); ++w) {
      const Wall& wl = walls[w];
      int ix0 = 0, ix1 = nx_ - 1, iy0 = 0, iy1 = ny_ - 1;
      if (wl.kind == Wall::Kind::Segment) {
        ix0 = col(std::min(wl.x0, wl.x1) - reach), ix1 = col(std::max(wl.x0, wl.x1) + reach);
        iy0 = row(std::min(wl.y0, wl.y1) - reach), iy1 = row(std::max(wl.y0, wl.y1) + reach);
      }
      for (int j = iy0; j <= iy1; ++j) {
        for (int i = ix0; i <= ix1; ++i) {
          const std::size_t c = static_cast<std::size_t>(j) * nx_ + i;
          if (pass == 0) {
            ++start_[c + 1];
          } else {
            list_[fill_[c]++] = w;
          }
        }
      }
    }
    if (pass == 0) {
      for (std::size_t c = 0; c < n_cells; ++c) {
        start_[c + 1] += start_[c];
      }
      total = start_[n_cells];
      if (total > 16 * n + 100000) { // registering them costs more than testing them all
        nx_ = ny_ = 0;
        return;
      }
      list_.resize(total);
      fill_.assign(start_.begin(), start_.end() - 1);
    }
  }
}

std::span<const std::uint32_t> WallGrid::candidates(double x, double y) const {
  if (nx_ == 0) {
    return all_;
  }
  if (!(x >= x0_ && x <= x1_ && y >= y0_ && y <= y1_)) {
    return lines_; // beyond every segment's reach
  }
  const std::size_t c = static_cast<std::size_t>(row(y)) * nx_ + col(x);
  return {list_.data() + start_[c], start_[c + 1] - start_[c]};
}

} // namespace dem
