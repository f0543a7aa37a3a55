#pragma once
/// The contact law, composed from sub-models named in the case (LAMMPS GRANULAR style):
///   normal     = "hooke" | "hertz"
///   damping    = "none" | "gamma" | "restitution"
///   tangential = "none" | "linear_history"   (spring + dashpot + Coulomb slider, the paper's)
///   rolling    = "none" | "constant"         (constant-torque rolling resistance)
/// The solver picks one compiled kernel for the combination (no per-contact flags).

#include <string>

namespace dem {

// The sub-models of each kind, X(Enumerator, "name in the case"): the enums, the names, the
// readers and, through dem_solver/src/contact/catalogue.hpp, the kernels, the plain reference,
// the time step and the checks all come from these lists. A new sub-model is one line here,
// its struct contact::<Kind><Enumerator> in src/contact/<kind>.hpp (and its parameters below),
// and its name among the schema's choices (coupler/case/schema/dem.toml).
#define DEM_NORMAL_MODELS(X) X(Hooke, "hooke") X(Hertz, "hertz")
#define DEM_DAMPING_MODELS(X) X(None, "none") X(Gamma, "gamma") X(Restitution, "restitution")
#define DEM_TANGENTIAL_MODELS(X) X(None, "none") X(LinearHistory, "linear_history")
#define DEM_ROLLING_MODELS(X) X(None, "none") X(Constant, "constant")

#define DEM_MODEL_ENUMERATOR(e, name) e,
enum class NormalModel { DEM_NORMAL_MODELS(DEM_MODEL_ENUMERATOR) };
enum class DampingModel { DEM_DAMPING_MODELS(DEM_MODEL_ENUMERATOR) };
enum class TangentialModel { DEM_TANGENTIAL_MODELS(DEM_MODEL_ENUMERATOR) };
enum class RollingModel { DEM_ROLLING_MODELS(DEM_MODEL_ENUMERATOR) };
#undef DEM_MODEL_ENUMERATOR

struct ContactLaw {
  NormalModel normal = NormalModel::Hooke;
  double kn = 1.0e4;           ///< N/m, Hooke normal stiffness
  double youngs_modulus = 0.0; ///< Pa, Hertz: of the grains (walls are of the same material)
  double poisson_ratio = 0.0;  ///< Hertz

  DampingModel damping = DampingModel::None;
  double gamma_n = 0.0;     ///< 1/s, normal damping force m_eff * gamma_n * v_n
  double restitution = 1.0; ///< normal coefficient of restitution in (0, 1]

  TangentialModel tangential = TangentialModel::None;
  double kt = 0.0;      ///< N/m, tangential spring
  double gamma_t = 0.0; ///< 1/s, tangential damping m_eff * gamma_t * v_t
  double mu = 0.0;      ///< Coulomb friction coefficient (slider limit mu |F_n|)

  RollingModel rolling = RollingModel::None;
  double mu_roll = 0.0; ///< rolling resistance torque mu_roll * R_eff * |F_n|

  /// Hertz effective modulus E* of two grains of the same material, Pa:
  /// 1/E* = 2 (1 - nu^2) / E. A wall contact uses the same E* (wall of the grain material).
  double hertz_effective_modulus() const;
  /// Hooke: damping ratio zeta from the restitution coefficient
  /// (zeta = -ln e / sqrt(pi^2 + ln^2 e)); 0 without restitution damping.
  double damping_ratio() const;
  /// Factor f in c = f sqrt(m_eff S) for restitution damping, with S the normal stiffness
  /// (kn for Hooke, 2 E* sqrt(R* delta) for Hertz; the Hertz form is Tsuji's / LAMMPS').
  double restitution_factor() const;
  /// Names as the case writes them, e.g. "hooke+restitution+linear_history+none".
  std::string describe() const;
  /// Throws std::invalid_argument naming the parameter when a value is out of range.
  void validate() const;
};

/// Each sub-model's name as the case writes it.
const char* model_name(NormalModel m);
const char* model_name(DampingModel m);
const char* model_name(TangentialModel m);
const char* model_name(RollingModel m);

/// Throw std::invalid_argument naming the key and its choices for a name not in the list.
NormalModel normal_model_from_string(const std::string& s);
DampingModel damping_model_from_string(const std::string& s);
TangentialModel tangential_model_from_string(const std::string& s);
RollingModel rolling_model_from_string(const std::string& s);

/// For the sub-models' validate(): throws std::invalid_argument "contact law: KEY = V: WHY".
void require_parameter(bool ok, const std::string& key, double value, const std::string& why);

} // namespace dem
