#pragma once
/// Where the mechanical energy went. balance() = (kinetic + elastic) - (initial + external
/// work - dissipated): zero for an exact integrator, O(dt^2) bounded for velocity Verlet.

namespace dem {

struct EnergyLedger {
  double kinetic = 0.0;               ///< J, translational + rotational, at the step's end
  double elastic_normal = 0.0;        ///< J, stored in normal springs
  double elastic_tangential = 0.0;    ///< J, stored in tangential springs
  double dissipated_normal = 0.0;     ///< J, normal dashpots, since the start
  double dissipated_tangential = 0.0; ///< J, tangential dashpots and Coulomb sliding
  double dissipated_rolling = 0.0;    ///< J, rolling resistance
  double dissipated_local = 0.0;      ///< J, local non-viscous (Cundall) damping
  double external_work = 0.0;         ///< J, work of gravity and body forces since the start
  double initial = 0.0;               ///< J, kinetic + elastic at the start
  double elastic_bond = 0.0;          ///< J, stored in tensile bonds (bond_set.hpp)
  /// J, taken out of the system: elastic energy of broken bonds, kinetic energy of removed
  /// particles (the sink, the domain limit).
  double removed = 0.0;

  double elastic() const { return elastic_normal + elastic_tangential + elastic_bond; }
  double dissipated() const {
    return dissipated_normal + dissipated_tangential + dissipated_rolling + dissipated_local +
           removed;
  }
  double total() const { return kinetic + elastic(); }
  /// J, energy not accounted for (positive: created by the integration).
  double balance() const { return total() - (initial + external_work - dissipated()); }
  /// J, the size of the energy flows, to make balance() relative.
  double scale() const;
};

} // namespace dem
