#pragma once
/// Linear-cell broad phase and a half Verlet list with a skin. Entries of particle i are the
/// pairs (i, j) found in i's cell (j after i) and in the four "forward" neighbour cells, so
/// each pair appears once. Contact history (the tangential spring) lives beside the entry and
/// is carried across rebuilds by particle pair (through the previous list and each particle's
/// storage index before the re-sort; by id pair after a removal or a restart), so storage
/// order never leaks into physics.

#include "dem/particles.hpp"
#include "dem/wall.hpp"

#include <algorithm>
#include <cstdint>
#include <span>
#include <vector>

namespace dem {

/// Simulation box. A periodic direction spans [min, max); in an open direction the bounds are
/// only an input check (particles must start inside) and the cells follow the particles.
struct Domain {
  double xmin = 0.0, xmax = 1.0; ///< m
  double ymin = 0.0, ymax = 1.0; ///< m
  bool periodic_x = false;
  bool periodic_y = false;
  double lx() const { return xmax - xmin; }
  double ly() const { return ymax - ymin; }
};

/// The walls that can come within `reach` of a point: a coarse grid over the segments' boxes
/// grown by reach (lines, unbounded, are in every cell and beyond the grid). The candidates of
/// a point are in increasing wall index, a superset of the walls within reach.
class WallGrid {
public:
  /// `cell`: the cell width to start from (m); at most ~4 cells per particle of `n`.
  void build(const std::vector<Wall>& walls, double reach, double cell, std::size_t n);
  std::span<const std::uint32_t> candidates(double x, double y) const;

private:
  // The grid column / row of a coordinate, clamped to the grid.
  int col(double x) const { return std::clamp(static_cast<int>((x - x0_) / h_), 0, nx_ - 1); }
  int row(double y) const { return std::clamp(static_cast<int>((y - y0_) / h_), 0, ny_ - 1); }
  double x0_ = 0.0, y0_ = 0.0, x1_ = 0.0, y1_ = 0.0, h_ = 1.0; // m
  int nx_ = 0, ny_ = 0;                                        // 0: no grid, every wall
  std::vector<std::uint32_t> start_, list_, fill_, all_, lines_;
};

class NeighborList {
public:
  /// Entries of particle i: [offset[i], offset[i+1]).
  std::vector<std::uint32_t> offset;
  std::vector<std::uint32_t> other; ///< index j of the second particle of each entry
  std::vector<std::uint8_t> image;  ///< periodic image code of j (see image_shift), if periodic
  std::vector<double> shear;        ///< m, tangential spring elongation of each entry
  /// kg, effective mass 1/(1/m_i + 1/m_j) of each entry, filled only when there are polygons
  /// (their kernel loads it); the disc kernels divide instead, which costs less than the load.
  std::vector<double> m_eff;
  /// With polygons, per entry: the edge that last proved the pair apart (polygon_overlap's
  /// `apart`; 0 none). A hint for the next step's test, cleared at each build.
  std::vector<std::uint16_t> apart_edge;
  /// N, the last normal and tangential dashpot forces of each entry (2 per entry), kept only
  /// when the law has a dashpot (build's keep_dashpot): the exact Verlet dissipation needs them.
  std::vector<double> dashpot;
  /// N m, the rolling torque of each entry's last evaluation, kept only when the law has
  /// rolling resistance (build's keep_roll): the ledger books the mean of the last two.
  std::vector<double> roll;

  /// Particle-wall entries, sorted by particle index.
  std::vector<std::uint32_t> wall_particle;
  std::vector<std::uint32_t> wall_index;
  std::vector<double> wall_shear;   ///< m
  std::vector<double> wall_dashpot; ///< N, as `dashpot`, 2 per wall entry
  std::vector<double> wall_roll;    ///< N m, as `roll`

  /// Positions at the last build, for the skin/2 displacement check.
  std::vector<double> x_ref, y_ref;

  std::size_t n_entries() const { return other.size(); }
  /// Bytes the list holds: entries, wall entries, the previous build's list (the history
  /// across the next re-sort), the build's buffers (capacities).
  std::size_t bytes() const;
  std::size_t n_builds() const { return n_builds_; }
  /// Largest j - i over the entries with j > i: how far ahead of particle i a force can still
  /// receive a contribution (one row of cells in cell order).
  std::uint32_t reach() const { return reach_; }

  /// Sorts `p` by cell (permuting every array; not when `sort` is false, for tests), wraps
  /// periodic coordinates, rebuilds the list with cutoff r_i + r_j + skin, and carries contact
  /// history over by id pair.
  void build(Particles& p, const Domain& domain, const std::vector<Wall>& walls, double skin,
             bool keep_dashpot, bool keep_roll, bool sort = true);
  /// Keeps the contact history by id pair for the next build(); call it before erasing or
  /// reordering particles behind the list's back (removals), which build() could not map.
  void save_history(const Particles& p);
  /// Contact history of one particle pair, keyed by the id pair (for carrying it to another
  /// System: a staged run's next stage, a restart).
  struct HistoryRecord {
    std::uint64_t key; ///< the id pair (lo << 32 | hi)
    double shear, dn, dt;
    double roll = 0.0; ///< N m, the last rolling torque
  };
  /// The particle pairs' history as the list holds it now (wall entries are not included).
  std::vector<HistoryRecord> history(const Particles& p) const;
  /// The particle-wall entries' history (key: particle id << 16 | wall index).
  std::vector<HistoryRecord> wall_history(const Particles& p) const;
  /// Makes `pairs` (and `walls`) the history the next build() restores (instead of the
  /// list's own).
  void adopt_history(std::vector<HistoryRecord> pairs, std::vector<HistoryRecord> walls = {});

  /// m, x_i - x_j and y_i - y_j of entry e of particle i, to the entry's periodic image of j
  /// (for the loops outside the kernels; the list must match p's storage).
  void separation(const Particles& p, std::size_t i, std::uint32_t e, double& dx,
                  double& dy) const {
    dx = p.x[i] - p.x[other[e]];
    dy = p.y[i] - p.y[other[e]];
    if (!image.empty()) {
      dx -= shift_x_[image[e]];
      dy -= shift_y_[image[e]];
    }
  }
  /// m, displacement of (dx, dy) shift for image code c, so that dx = x_i - x_j - sx.
  double shift_x(std::uint8_t c) const { return shift_x_[c]; }
  double shift_y(std::uint8_t c) const { return shift_y_[c]; }

private:
  std::size_t n_builds_ = 0;
  std::uint32_t reach_ = 0;
  double shift_x_[9] = {}, shift_y_[9] = {};
  using Saved = HistoryRecord;
  // Scratch buffers kept across rebuilds so a rebuild allocates only when N grows.
  std::vector<std::uint32_t> cell_of_, cell_start_, perm_, count_, cell_members_;
  std::vector<double> scratch_;
  WallGrid wall_grid_;
  /// One piece of a build's particles: its entries, then joined in order.
  struct Chunk {
    std::vector<std::uint32_t> other; // the first `kept` are the chunk's entries (the rest
    std::vector<std::uint8_t> image;  // is room for the search's branch-free writes)
    std::size_t kept = 0;
    std::vector<std::uint32_t> wall_particle, wall_index;
    std::vector<Saved> wall_history;
    std::size_t base = 0;    ///< its first entry in the joined list
    std::uint32_t reach = 0; ///< reach() over its entries
  };
  std::vector<Chunk> chunks_;
  // The list before this build, its indices the storage's before the re-sort: the history
  // is found again through old_index_ (the old index of each particle now), the pair's entry
  // under either of its particles.
  std::vector<std::uint32_t> old_index_, old_offset_, old_other_, old_wall_start_, old_wall_index_;
  std::vector<double> old_shear_, old_dashpot_, old_roll_, old_wall_shear_, old_wall_dashpot_,
      old_wall_roll_;
  bool old_dash_ = false, old_wall_dash_ = false, old_roll_kept_ = false,
       old_wall_roll_kept_ = false;
  // By id pair instead, after save_history() (a removal) or adopt_history() (a restart).
  std::vector<Saved> saved_, saved_wall_;
  bool saved_valid_ = false;
};

} // namespace dem
