#pragma once
// The sub-models of each kind as types, from the lists in dem/contact_law.hpp: with_normal(c, f)
// calls f(std::type_identity<S>{}) with S the struct of the case's normal model, and so on.
// The kernel tables (disc and polygon), the plain reference, the time step and the checks are
// written once over these, so a new sub-model needs no edit here.

#include "contact/damping.hpp"
#include "contact/normal.hpp"
#include "contact/rolling.hpp"
#include "contact/tangential.hpp"
#include "dem/contact_law.hpp"

#include <stdexcept>
#include <type_traits>

namespace dem::contact {

#define DEM_MODEL_CASE(Kind, e)                                                                    \
  case Kind##Model::e:                                                                             \
    return visit(std::type_identity<Kind##e>{});
#define DEM_NORMAL_CASE(e, name) DEM_MODEL_CASE(Normal, e)
#define DEM_DAMPING_CASE(e, name) DEM_MODEL_CASE(Damping, e)
#define DEM_TANGENTIAL_CASE(e, name) DEM_MODEL_CASE(Tangential, e)
#define DEM_ROLLING_CASE(e, name) DEM_MODEL_CASE(Rolling, e)

template <class F> decltype(auto) with_normal(const ContactLaw& c, F&& f) {
  auto& visit = f;
  switch (c.normal) { DEM_NORMAL_MODELS(DEM_NORMAL_CASE) }
  throw std::logic_error("contact law: unknown normal model");
}

template <class F> decltype(auto) with_damping(const ContactLaw& c, F&& f) {
  auto& visit = f;
  switch (c.damping) { DEM_DAMPING_MODELS(DEM_DAMPING_CASE) }
  throw std::logic_error("contact law: unknown damping model");
}

/// The damping the kernels run: a model idle for these parameters (restitution 1) runs as none.
template <class F> decltype(auto) with_running_damping(const ContactLaw& c, F&& f) {
  return with_damping(c, [&]<class D>(std::type_identity<D> t) -> decltype(auto) {
    if constexpr (requires { D::idle(c); }) {
      if (D::idle(c)) {
        return f(std::type_identity<DampingNone>{});
      }
    }
    return f(t);
  });
}

template <class F> decltype(auto) with_tangential(const ContactLaw& c, F&& f) {
  auto& visit = f;
  switch (c.tangential) { DEM_TANGENTIAL_MODELS(DEM_TANGENTIAL_CASE) }
  throw std::logic_error("contact law: unknown tangential model");
}

template <class F> decltype(auto) with_rolling(const ContactLaw& c, F&& f) {
  auto& visit = f;
  switch (c.rolling) { DEM_ROLLING_MODELS(DEM_ROLLING_CASE) }
  throw std::logic_error("contact law: unknown rolling model");
}

#undef DEM_MODEL_CASE
#undef DEM_NORMAL_CASE
#undef DEM_DAMPING_CASE
#undef DEM_TANGENTIAL_CASE
#undef DEM_ROLLING_CASE

/// f(type_identity<Normal>, type_identity<Damping>, type_identity<Tangential>,
/// type_identity<Rolling>) for the four sub-models the kernels run for the case.
template <class F> decltype(auto) with_models(const ContactLaw& c, F&& f) {
  return with_normal(c, [&](auto n) -> decltype(auto) {
    return with_running_damping(c, [&](auto d) -> decltype(auto) {
      return with_tangential(c, [&](auto t) -> decltype(auto) {
        return with_rolling(c, [&](auto r) -> decltype(auto) { return f(n, d, t, r); });
      });
    });
  });
}

} // namespace dem::contact
