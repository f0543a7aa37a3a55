#pragma once
/// The coupling-interval guide (docs/COUPLING.md "Exchange interval"), in the spirit of
/// CFDEM's checkCouplingInterval: cosim prints the scene's time scales at the start of a run
/// and warns, once, when the exchange window is longer than the speed-against-error study
/// (bench/speed_vs_error) found safe.
///
/// The scales come from the participants: every POROSITY carries the DEM's `scale.dt`,
/// `scale.dt_crit`, `scale.h_min` (m) and, once a fluid force is applied, `scale.move_time`:
/// the time the fastest grain needs to move `scale.move_fraction` (0.05) x h_min from rest
/// under the fluid force alone. A transient fluid model's PRESSURE carries
/// `scale.diffusion_time` (the domain's L^2 S mu / k) and `scale.element_diffusion_time`
/// (the smallest triangle's).

#include "coupler/message.hpp"

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace coupler::cosim {

class IntervalGuide {
public:
  /// window / move_time beyond which the guide warns. bench/speed_vs_error (COUPLING.md,
  /// "Exchange interval") found every quantity within tolerance (pressure and force within
  /// 1 %) at 0.43 (radial_well, n = 100) and 0.85 (case B, n = 100), and out of it from 0.87
  /// (radial_well, n = 200; case B fails from 1.7): 0.5 keeps a margin below every failure.
  static constexpr double kSafeRatio = 0.5;

  /// `exchange_every` the fixed n, 0 for "auto" (the DEM then sizes the windows itself and
  /// nothing is warned).
  explicit IntervalGuide(std::int64_t exchange_every) : every_(exchange_every) {}

  /// What to say about POROSITY(k): the time scales at the first, a warning the first time
  /// the window exceeds kSafeRatio x move_time. Lines without a trailing newline.
  std::vector<std::string> porosity(const Message& m);
  /// What to say about the first PRESSURE carrying diffusion times (the transient model).
  std::vector<std::string> pressure(const Message& m);

private:
  std::int64_t every_;
  bool printed_ = false, warned_ = false, printed_fluid_ = false;
  std::optional<double> dt_;
};

} // namespace coupler::cosim
