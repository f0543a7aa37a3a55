#pragma once
/// The conservation checks: named checks cosim evaluates at every exchange window from the
/// data the participants exchange (and the figures they add as totals.* / stats.* fields).
/// A solver only has to send its figures; the checks and their reporting live here.

#include "coupler/coupling_mesh.hpp"

#include <array>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace coupler {
class Case;
}

namespace coupler::cosim {

enum class CheckAction { Warn, Fail, Off };
/// NotAvailable: the participant did not send the figures the check needs (never a pass).
enum class CheckStatus { Ok, Warn, Fail, NotAvailable, Off };

std::string to_string(CheckAction a);
/// "ok", "WARN", "FAIL", "n/a", "off".
std::string to_string(CheckStatus s);
/// The integer stored in coupling.h5: 0 ok, 1 warn, 2 fail, -1 n/a, -2 off.
int status_code(CheckStatus s);

struct CheckSetting {
  double tolerance = 0.0; ///< relative error above which the check does not pass
  CheckAction action = CheckAction::Warn;
};

struct CheckResult {
  std::string name;
  CheckStatus status = CheckStatus::NotAvailable;
  double value = 0.0;     ///< what was measured (unit of the check)
  double reference = 0.0; ///< what it should equal
  double rel_error = 0.0; ///< |value - reference| / scale; the scale is each check's own
                          ///< (docs/OUTPUT.md): |reference| for most
  /// Vector checks (action_reaction): x, y components of value and reference, N.
  std::array<double, 2> value_xy{0.0, 0.0}, reference_xy{0.0, 0.0};
  std::string note; ///< why n/a, or what is off
};

/// What the checks see of window k. Pointers are null where the data does not exist (no
/// shadow model; the final state N has no PRESSURE; window 0 has no previous window).
struct WindowState {
  std::int64_t window = 0;
  const CouplingMesh* mesh = nullptr;
  const std::vector<double>* areas = nullptr;      ///< m^2 per triangle
  const PorosityData* porosity = nullptr;          ///< POROSITY(k)
  const PressureData* pressure = nullptr;          ///< primary PRESSURE(k)
  const PressureData* shadow = nullptr;            ///< shadow PRESSURE(k)
  const PorosityData* previous_porosity = nullptr; ///< POROSITY(k-1)
  const PressureData* previous_pressure = nullptr; ///< primary PRESSURE(k-1)
  std::optional<double> thickness; ///< m, from the case when the DEM does not send it
  /// The DEM's fluid force model (its HELLO capability): "overlap" (or empty) and "seepage"
  /// have an exact identity for the total force; "centroid" has none.
  std::string fluid_force;
  /// The DEM's seepage factor limit (capability.seepage_porosity_limit); absent: the factor is
  /// 1 / (1 - phi) everywhere (a DEM that does not bound it).
  std::optional<double> seepage_porosity_limit;
};

/// sum_e (1 - phi_e) A_e, m^2.
double solid_area(const std::vector<double>& areas, const std::vector<double>& porosity);
/// Gradient of the linear interpolant of nodal `pressure` on each triangle, Pa/m (x, y).
std::vector<std::array<double, 2>> pressure_gradients(const CouplingMesh& mesh,
                                                      const std::vector<double>& pressure);
/// -t * sum_e S_e grad(p)_e with S_e = (1 - phi_e) A_e: the force the fluid exerts on the
/// solid, N, which the DEM's applied fluid force must equal.
std::array<double, 2> fluid_force_on_solid(const CouplingMesh& mesh,
                                           const std::vector<double>& areas,
                                           const std::vector<double>& porosity,
                                           const std::vector<double>& pressure, double thickness);

class ConservationChecks {
public:
  /// The checks, in the order they are evaluated and printed.
  static const std::vector<std::string>& check_names();
  /// Tolerance and action of a check the case does not configure.
  static CheckSetting default_setting(const std::string& check);

  /// Unconfigured checks get default_setting().
  explicit ConservationChecks(std::map<std::string, CheckSetting> settings = {});
  /// Settings from [checks.<check>] tables; thickness from flow.thickness or dem.thickness.
  static ConservationChecks from_case(const Case& c);

  const CheckSetting& setting(const std::string& check) const { return settings_.at(check); }
  std::optional<double> thickness() const { return thickness_; }
  void set_thickness(std::optional<double> t) { thickness_ = t; }

  /// Every check, in check_names() order (status Off for those switched off).
  std::vector<CheckResult> evaluate(const WindowState& w) const;
  /// "window 3  t = 0.003 s  solid_volume 2.1e-16 ok  fluid_mass 4.0e-15 ok  inventory n/a"
  /// (relative errors; off checks left out).
  static std::string summary(std::int64_t window, double time,
                             const std::vector<CheckResult>& results);
  /// True for the checks that need window k's PRESSURE (n/a in the final window N, which has
  /// none).
  static bool needs_pressure(const std::string& check);
  /// The first failing result whose action is fail, if any.
  static const CheckResult* first_failure(const std::vector<CheckResult>& results);

private:
  CheckResult judge(CheckResult r) const;
  std::map<std::string, CheckSetting> settings_;
  std::optional<double> thickness_;
};

} // namespace coupler::cosim
