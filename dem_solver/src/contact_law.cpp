#include "dem/contact_law.hpp"

#include "contact/catalogue.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace dem {

double ContactLaw::hertz_effective_modulus() const {
  return youngs_modulus / (2.0 * (1.0 - poisson_ratio * poisson_ratio));
}

double ContactLaw::damping_ratio() const {
  if (damping != DampingModel::Restitution || restitution >= 1.0) {
    return 0.0;
  }
  const double le = std::log(restitution);
  return -le / std::sqrt(std::numbers::pi * std::numbers::pi + le * le);
}

double ContactLaw::restitution_factor() const {
  if (damping != DampingModel::Restitution || restitution >= 1.0) {
    return 0.0;
  }
  if (normal == NormalModel::Hooke) {
    return 2.0 * damping_ratio(); // c = 2 zeta sqrt(m_eff kn)
  }
  // Tsuji et al. (1992) / LAMMPS: c = 2 sqrt(5/6) |beta| sqrt(m_eff S_n).
  return 2.0 * std::sqrt(5.0 / 6.0) * damping_ratio();
}

#define DEM_MODEL_NAME(e, name)                                                                    \
  case Model::e:                                                                                   \
    return name;
#define DEM_MODEL_FROM(e, name)                                                                    \
  if (s == name)                                                                                   \
    return Model::e;
#define DEM_MODEL_CHOICE(e, name)                                                                  \
  choices += std::string(choices.empty() ? "" : ", ") + "\"" + name + "\"";
#define DEM_MODEL_FUNCTIONS(Model_, LIST, key)                                                     \
  const char* model_name(Model_ m) {                                                               \
    using Model = Model_;                                                                          \
    switch (m) { LIST(DEM_MODEL_NAME) }                                                            \
    return "?";                                                                                    \
  }                                                                                                \
  Model_ key##_model_from_string(const std::string& s) {                                           \
    using Model = Model_;                                                                          \
    LIST(DEM_MODEL_FROM)                                                                           \
    std::string choices;                                                                           \
    LIST(DEM_MODEL_CHOICE)                                                                         \
    throw std::invalid_argument(#key " = \"" + s + "\": expected one of " + choices);              \
  }

DEM_MODEL_FUNCTIONS(NormalModel, DEM_NORMAL_MODELS, normal)
DEM_MODEL_FUNCTIONS(DampingModel, DEM_DAMPING_MODELS, damping)
DEM_MODEL_FUNCTIONS(TangentialModel, DEM_TANGENTIAL_MODELS, tangential)
DEM_MODEL_FUNCTIONS(RollingModel, DEM_ROLLING_MODELS, rolling)

void require_parameter(bool ok, const std::string& key, double value, const std::string& why) {
  if (!ok) {
    throw std::invalid_argument("contact law: " + key + " = " + std::to_string(value) + ": " + why);
  }
}

std::string ContactLaw::describe() const {
  return std::string(model_name(normal)) + "+" + model_name(damping) + "+" +
         model_name(tangential) + "+" + model_name(rolling);
}

void ContactLaw::validate() const {
  auto check = [this](auto model) { decltype(model)::type::validate(*this); };
  contact::with_normal(*this, check);
  contact::with_damping(*this, check);
  contact::with_tangential(*this, check);
  contact::with_rolling(*this, check);
}

} // namespace dem
