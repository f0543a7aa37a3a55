#pragma once
/// A virtual laboratory test of the study's bonded material: the strength the hole's wall has,
/// measured on a box sample made and bonded the way the perforation scene is, so the failure
/// threshold can be predicted before a sweep runs.
///
///  1. a packing of the same grains in a box, by radius growth between four walls;
///  2. four rigid platens (the grains within `layer` of each side; never touching each other)
///     push with sigma_0, ramped in, the walls behind them as stops; settled;
///  3. bonded at every contact of that loaded state (bonds start unstressed under sigma_0);
///     the walls go;
///  4. the side platens' stress falls from sigma_0 to 0 over `unload_time` (the hole's wall
///     loses its radial support), then the axial stress rises at `rate` until the sample fails
///     (its axial strain runs away) or `max_stress` is reached.
///
/// The peak deviator q_f (axial - lateral stress) is what the bonded material carries on that
/// path: below sigma_0 it fails while its sides are released (a free face cannot stand), above
/// it its hoop-like axial stress at free sides; scripts/lab_test.py compares it with the
/// stresses of the hole's wall.

#include "dem/packing.hpp"
#include "dem/system.hpp"

#include <vector>

namespace dem {

struct LabTestSpec {
  double stress = 0.0; ///< Pa, sigma_0: the isotropic stress the sample is bonded under
  double layer = 0.0;  ///< m, platen depth; 0 = 2.5 radius_max
  double ramp = 1e-3;  ///< s, sigma_0 ramped in
  std::int64_t settle_steps = 20000;
  double unload_time = 2e-3; ///< s, side stress sigma_0 -> 0
  double rate = 2e8;         ///< Pa/s, axial stress rate after the unloading
  double max_stress = 0.0;   ///< Pa, stop here if it has not failed; 0 = 20 sigma_0
  /// 1/s: the axial strain rate that counts as failure (the elastic response to `rate` is
  /// ~rate / E ~ 2 /s for the study's grains; a failing sample runs away far past that)
  double failure_strain_rate = 50.0;
};

struct LabTestResult {
  std::vector<double> time, axial_stress, lateral_stress, axial_strain; ///< s, Pa, Pa, -
  std::vector<std::size_t> bonds_broken;
  double peak_axial_stress = 0.0; ///< Pa, the largest axial stress before failure
  /// Pa, the largest deviator (axial - lateral) before failure: below sigma_0 when the sample
  /// fails while its sides are released (it cannot hold sigma_0 at a free face).
  double peak_deviator = 0.0;
  bool failed = false;              ///< false: max_stress reached intact
  std::size_t bonds = 0;            ///< bonds made in stage 3
  double width = 0.0, height = 0.0; ///< m, the platens' inner faces at the start of stage 4
};

/// Runs the test on a packing `pack` (region box, in `domain`, with `walls` around it).
LabTestResult lab_test(const PackingSpec& pack, const LabTestSpec& spec, const ContactLaw& law,
                       const BondLaw& bonds, Settings settings, const Domain& domain,
                       const std::vector<Wall>& walls, double density);

} // namespace dem
