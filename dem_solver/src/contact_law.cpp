#include "dem/contact_law.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace dem {

double ContactLaw::hertz_effective_modulus() const {
  return youngs_modulus / (2.0 * (1.0 - poisson_ratio * poisson_ratio));
}

double ContactLaw::damping_ratio() const {
  if (damping != DampingModel::Restitution || restitution >= 1.0)
    return 0.0;
  const double le = std::log(restitution);
  return -le / std::sqrt(std::numbers::pi * std::numbers::pi + le * le);
}

double ContactLaw::restitution_factor() const {
  if (damping != DampingModel::Restitution || restitution >= 1.0)
    return 0.0;
  if (normal == NormalModel::Hooke)
    return 2.0 * damping_ratio(); // c = 2 zeta sqrt(m_eff kn)
  // Tsuji et al. (1992) / LAMMPS: c = 2 sqrt(5/6) |beta| sqrt(m_eff S_n).
  return 2.0 * std::sqrt(5.0 / 6.0) * damping_ratio();
}

namespace {
const char* name(NormalModel m) {
  return m == NormalModel::Hooke ? "hooke" : "hertz";
}
const char* name(DampingModel m) {
  switch (m) {
  case DampingModel::None:
    return "none";
  case DampingModel::Gamma:
    return "gamma";
  default:
    return "restitution";
  }
}
const char* name(TangentialModel m) {
  return m == TangentialModel::None ? "none" : "linear_history";
}
const char* name(RollingModel m) {
  return m == RollingModel::None ? "none" : "constant";
}

void require(bool ok, const std::string& key, double value, const std::string& why) {
  if (!ok)
    throw std::invalid_argument("contact law: " + key + " = " + std::to_string(value) + ": " + why);
}
} // namespace

std::string ContactLaw::describe() const {
  return std::string(name(normal)) + "+" + name(damping) + "+" + name(tangential) + "+" +
         name(rolling);
}

void ContactLaw::validate() const {
  if (normal == NormalModel::Hooke)
    require(kn > 0.0 && std::isfinite(kn), "kn", kn, "must be positive");
  else {
    require(youngs_modulus > 0.0, "youngs_modulus", youngs_modulus, "must be positive");
    require(poisson_ratio > -1.0 && poisson_ratio < 0.5, "poisson_ratio", poisson_ratio,
            "must be in (-1, 0.5)");
  }
  if (damping == DampingModel::Gamma)
    require(gamma_n >= 0.0, "gamma_n", gamma_n, "must be >= 0");
  if (damping == DampingModel::Restitution)
    require(restitution > 0.0 && restitution <= 1.0, "restitution", restitution,
            "must be in (0, 1]");
  if (tangential == TangentialModel::LinearHistory) {
    require(kt > 0.0, "kt", kt, "must be positive");
    require(gamma_t >= 0.0, "gamma_t", gamma_t, "must be >= 0");
    require(mu >= 0.0, "mu", mu, "must be >= 0");
  }
  if (rolling == RollingModel::Constant)
    require(mu_roll >= 0.0, "mu_roll", mu_roll, "must be >= 0");
}

NormalModel normal_model_from_string(const std::string& s) {
  if (s == "hooke")
    return NormalModel::Hooke;
  if (s == "hertz")
    return NormalModel::Hertz;
  throw std::invalid_argument("normal = \"" + s + "\": expected \"hooke\" or \"hertz\"");
}
DampingModel damping_model_from_string(const std::string& s) {
  if (s == "none")
    return DampingModel::None;
  if (s == "gamma")
    return DampingModel::Gamma;
  if (s == "restitution")
    return DampingModel::Restitution;
  throw std::invalid_argument("damping = \"" + s +
                              "\": expected \"none\", \"gamma\" or \"restitution\"");
}
TangentialModel tangential_model_from_string(const std::string& s) {
  if (s == "none")
    return TangentialModel::None;
  if (s == "linear_history")
    return TangentialModel::LinearHistory;
  throw std::invalid_argument("tangential = \"" + s +
                              "\": expected \"none\" or \"linear_history\"");
}
RollingModel rolling_model_from_string(const std::string& s) {
  if (s == "none")
    return RollingModel::None;
  if (s == "constant")
    return RollingModel::Constant;
  throw std::invalid_argument("rolling = \"" + s + "\": expected \"none\" or \"constant\"");
}

} // namespace dem
