#include "flow/permeability_law.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace flow {

PermeabilityKind PermeabilityLaw::kind_from_string(const std::string& name) {
  if (name == "kozeny_carman") {
    return PermeabilityKind::KozenyCarman;
  }
  if (name == "paper_literal") {
    return PermeabilityKind::PaperLiteral;
  }
  if (name == "constant") {
    return PermeabilityKind::Constant;
  }
  throw std::invalid_argument("unknown permeability law '" + name +
                              "' (expected kozeny_carman, paper_literal or constant)");
}

std::string PermeabilityLaw::to_string(PermeabilityKind kind) {
  switch (kind) {
  case PermeabilityKind::KozenyCarman:
    return "kozeny_carman";
  case PermeabilityKind::PaperLiteral:
    return "paper_literal";
  case PermeabilityKind::Constant:
    return "constant";
  }
  return "?";
}

double PermeabilityLaw::raw(double phi) const {
  switch (kind) {
  case PermeabilityKind::KozenyCarman: {
    if (phi >= 1.0) {
      return std::numeric_limits<double>::infinity();
    }
    // C e^3/(1+e) with e = phi/(1-phi), written as C phi^3/(1-phi)^2 which avoids e -> inf.
    const double s = 1.0 - phi;
    return coefficient * phi * phi * phi / (s * s);
  }
  case PermeabilityKind::PaperLiteral:
    return coefficient * phi * phi * phi / (1.0 + phi);
  case PermeabilityKind::Constant:
    return value;
  }
  return 0.0;
}

PermeabilityReport evaluate(const PermeabilityLaw& law, std::span<const double> porosity,
                            std::vector<double>& k) {
  if (!(law.floor > 0.0) || !(law.cap >= law.floor) || !std::isfinite(law.cap)) {
    std::ostringstream os;
    os << "permeability bounds must satisfy 0 < floor <= cap < inf (floor = " << law.floor
       << " m^2, cap = " << law.cap << " m^2)";
    throw std::invalid_argument(os.str());
  }
  k.resize(porosity.size());
  PermeabilityReport rep;
  rep.k_min = std::numeric_limits<double>::infinity();
  rep.k_max = 0.0;
  for (std::size_t e = 0; e < porosity.size(); ++e) {
    const double phi = porosity[e];
    if (!std::isfinite(phi) || phi < 0.0 || phi > 1.0) {
      std::ostringstream os;
      os.precision(17);
      os << "porosity of triangle " << e << " is " << phi << " (must be finite, in [0, 1])";
      throw PorosityError(e, phi, os.str());
    }
    double v = law.raw(phi);
    if (std::isnan(v) || (law.kind == PermeabilityKind::Constant && !(v > 0.0))) {
      std::ostringstream os;
      os.precision(17);
      os << "permeability of triangle " << e << " is " << v << " m^2 (porosity " << phi
         << "): must be > 0";
      throw PorosityError(e, phi, os.str());
    }
    if (v < law.floor) {
      v = law.floor;
      ++rep.n_floored;
    } else if (v > law.cap) {
      v = law.cap;
      ++rep.n_capped;
    }
    k[e] = v;
    rep.k_min = std::min(rep.k_min, v);
    rep.k_max = std::max(rep.k_max, v);
  }
  if (porosity.empty()) {
    rep.k_min = 0.0;
  }
  return rep;
}

} // namespace flow
