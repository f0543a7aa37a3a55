#pragma once
/// Breakable tensile bonds (a 2-D parallel bond, after Potyondy & Cundall): each bonded pair
/// carries a normal spring that holds tension, a shear spring and a rotational spring, acting
/// in parallel with the ordinary contact law (which still pushes when the grains overlap).
///
/// Breakage: the bond breaks when its tensile normal force exceeds `tensile_strength`
/// (mode tensile) or the magnitude of its shear force exceeds `shear_strength` (mode shear);
/// the two are checked independently, tension first. The moment does not break a bond. A broken
/// bond is gone for good: the pair then interacts through the contact law only.
///
/// Bonds are keyed by the particle-id pair; storage indices are refreshed after every
/// neighbour rebuild, so re-sorting and removals never leak into the bond graph.

#include "dem/particles.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace dem {

struct BondLaw {
  double kn = 0.0;               ///< N/m, normal spring (tension and compression)
  double kt = 0.0;               ///< N/m, shear spring
  double kr = 0.0;               ///< N m/rad, rotational spring (0 = the bond carries no moment)
  double tensile_strength = 0.0; ///< N, largest tensile normal force
  double shear_strength = 0.0;   ///< N, largest shear force magnitude
  /// m, bonds are created between particles whose gap (distance - r_i - r_j) is below this
  /// (the contacts of a packing, and near-contacts).
  double gap_tolerance = 0.0;
  bool enabled() const { return kn > 0.0; }
  /// Throws std::invalid_argument naming the parameter when a value is out of range.
  void validate() const;
};

enum class BreakMode : std::uint8_t { Tensile = 0, Shear = 1 };

struct BondBreak {
  double time;             ///< s
  std::int64_t id_i, id_j; ///< the bonded particles
  BreakMode mode;
  double force; ///< N, the normal (tensile, positive) or shear force magnitude at the break
};

struct Bond {
  std::int64_t id_i, id_j;
  std::uint32_t i, j; ///< storage indices, valid after refresh_indices()
  double rest_length; ///< m, centre distance at creation (the bond starts unstressed)
  double rest_angle;  ///< rad, theta_i - theta_j at creation
  double shear;       ///< m, shear spring elongation along t = (-n_y, n_x), n from j to i
};

class BondSet {
public:
  BondLaw law;
  std::vector<Bond> bonds;       ///< intact bonds
  std::vector<BondBreak> breaks; ///< every break since the start, in time order

  bool empty() const { return bonds.empty(); }
  std::size_t size() const { return bonds.size(); }
  /// Adds a bond at the current configuration of particles i and j (storage indices).
  void add(const Particles& p, std::uint32_t i, std::uint32_t j);
  /// Rebuilds the storage indices from the ids (after a re-sort or a removal) and drops the
  /// bonds of particles no longer present. Returns the number of bonds dropped.
  std::size_t refresh_indices(const Particles& p);
  /// Adds the bond forces to p.fx, p.fy, p.torque, advancing the shear springs by dt
  /// (0 = evaluate only), breaks overloaded bonds (logged at `time`), and returns the
  /// elastic energy still stored (J). `released` gets the energy of the bonds broken now.
  /// (lx, ly) > 0 are periodic lengths for the minimum image (0 = not periodic).
  /// From 8,192 bonds up the bonds are evaluated in chunks of a fixed size, on `threads`
  /// threads, and their forces added per particle in bond order: the same bits on any number
  /// of threads. Fewer go through one loop, bond by bond.
  double add_forces(Particles& p, double dt, double time, double lx, double ly, double& released,
                    int threads = 1);
  /// To be called after writing `bonds` directly: the per-particle bond lists are remade.
  void changed() { graph_valid_ = false; }
  /// The critical time step of one bond between two of the lightest particles, s.
  /// The contact springs (kn_contact, kt_contact, N/m) act in parallel with the bond springs.
  double critical_time_step(double m_min, double inertia_min, double kn_contact,
                            double kt_contact) const;
  /// True if no stored bond names a particle that is not in `p` (or a wrong index).
  bool consistent(const Particles& p) const;

private:
  struct Pull { // what bond b does this step: its force on i (j gets the opposite), torques
    double fx, fy, ti, tj;
  };
  std::vector<Pull> pull_;
  std::vector<std::uint8_t> broke_; // 0 intact, 1 + BreakMode when it breaks this step
  std::vector<double> chunk_stored_, chunk_released_;
  std::vector<std::size_t> chunk_broken_;
  // Each particle's bonds in bond order (2 b + 0 as i, 2 b + 1 as j), CSR over particles.
  std::vector<std::uint32_t> graph_start_, graph_entry_;
  bool graph_valid_ = false;
  void make_graph(std::size_t n_particles);
  double add_serial(Particles& p, double dt, double time, double lx, double ly, double& released);
};

const char* to_string(BreakMode m);

} // namespace dem
