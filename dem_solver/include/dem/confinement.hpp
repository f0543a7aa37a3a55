#pragma once
/// The paper's scene made from a packing (its Fig. 2): an annulus of grains around a hole,
/// loaded by an in-situ stress sigma_0 through an outer ring of boundary particles that move
/// as rigid bodies, bonded at every contact in that loaded state, and then the hole's support
/// taken away gradually.
///
/// Stages, all in the DEM before the first step of the run:
///  1. the packing (make_packing: radius growth between two rings of wall chords);
///  2. load: the grains whose centre lies within `layer` of the outer radius form `segments`
///     rigid arcs (which never touch each other), each pushed towards the centre by the force
///     that sigma_0 exerts on its chord, ramped in over `ramp`; the inner chords hold the hole,
///     the outer ones stay behind the arcs as a stop; the grains settle (local damping) until
///     their kinetic energy is a small part of the elastic;
///  3. for the run: the outer chords go, the inner chords are replaced by the forces they exerted
///  at the end of
///     stage 2 (a ReleasedSupport that falls to zero over `hole_release`), the arcs keep
///     their force (no ramp) and get a stop after `travel`, and the contact history carries
///     over, so the run starts in the equilibrium of stage 2. The run bonds every contact.

#include "dem/packing.hpp"
#include "dem/system.hpp"

#include <cstdint>
#include <vector>

namespace dem {

struct ConfinementSpec {
  double stress = 0.0;           ///< Pa, sigma_0 (compressive)
  int segments = 16;             ///< rigid arcs of the outer ring
  double layer = 0.0;            ///< m, the ring's depth (centres within it of r_out)
  double ramp = 0.0;             ///< s, load ramp of stage 2
  std::int64_t settle_steps = 0; ///< most steps of stage 2 after the ramp
  double settle_ratio = 1e-4;    ///< stage 2 ends when kinetic < this x elastic energy
  double travel = 0.0;           ///< m, the arcs' stop in the run (0 = none)
  double hole_release = 0.0;     ///< s, the hole support's release time in the run
  double local_damping = 0.3;    ///< Cundall's alpha during stage 2 (quasi-static)
};

/// m, the ring's depth: spec.layer, or 2.5 radius_max when that is not given.
inline double boundary_layer(const ConfinementSpec& spec, const PackingSpec& pack) {
  return spec.layer > 0.0 ? spec.layer : 2.5 * pack.radius_max;
}

/// Stress averaged over the grains whose centre lies in r_min <= r < r_max (Love-Weber:
/// sum over their contacts of branch vector x force, over the ring's area times t), in polar
/// components about the centre, compression positive.
struct RingStress {
  double r_min = 0.0, r_max = 0.0; ///< m
  double radial = 0.0, hoop = 0.0; ///< Pa
  double shear = 0.0;              ///< Pa, r-theta component
  std::size_t grains = 0;
};

/// Rings of equal width between r_in and r_out (the grains' centres) about (cx, cy).
std::vector<RingStress> ring_stress(const System& s, double cx, double cy, double r_in,
                                    double r_out, int rings);

/// The state of stage 2, ready to be the initial state of the run.
struct ConfinedState {
  Particles particles;               ///< at rest
  std::vector<Wall> walls;           ///< the case's own walls (the ring's chords are gone)
  std::vector<BoundaryGroup> groups; ///< the arcs, ids and radial force, no ramp, with the stop
  ReleasedSupport support;           ///< the hole's wall as forces
  std::vector<NeighborList::HistoryRecord> history; ///< pair contact history at the end
  double boundary_radius = 0.0; ///< m, b: the inner face of the ring (r_out - layer)
  double arc_force = 0.0;       ///< N, each arc's force sigma_0 t 2 b sin(pi / segments)
  /// N, what the outer stop still carries at the end (sum of |F_n| on it): ~0 when sigma_0
  /// holds the ring; large when the packing's own pressure exceeds sigma_0.
  double outer_wall_force = 0.0;
  std::int64_t steps = 0;              ///< steps of stage 2
  double kinetic = 0.0, elastic = 0.0; ///< J at the end
  std::vector<RingStress> stress;      ///< the formation's stress at the end (stage 2's check)
  /// The deepest grain-grain overlap of the loaded state, over the smaller radius, and its
  /// pair: the run starts from it, so the run's overlap check must accept it (a grain wedged
  /// where two arcs' ends close in on it as the ring contracts is the usual culprit).
  double largest_overlap = 0.0;
  std::int64_t overlap_id_i = -1, overlap_id_j = -1;
};

/// Stage 2 from a packing made in an annulus (`pack.region` must be Annulus). Throws
/// InputError naming the key when the spec does not fit the packing.
ConfinedState confine(const PackingSpec& pack, const ConfinementSpec& spec,
                      const PackingResult& packing, const ContactLaw& law, Settings settings,
                      const Domain& domain);

} // namespace dem
